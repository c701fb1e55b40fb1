"""The paper's heuristic robot strategies (Sec. V-B and V-C), which ignore the graph."""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.game.config import GameConfig
from lfg.game.state import GameState
from lfg.planning.motion import human_goal_distances, move_toward, pick, robot_pos
from lfg.planning.task import TaskSpec


class TargetMemory(eqx.Module):
    """index: (*B) int32, the human or goal the robot committed to."""

    index: jax.Array


@dataclass(frozen=True)
class ToOnePlayer:
    """Adversarial: pick one human at random at the start and move at it to block its way."""

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> TargetMemory:
        return TargetMemory(jax.random.randint(key, state.t.shape, 0, config.n_humans, jnp.int32))

    def act(self, key, rstate: TargetMemory, state: GameState, config: GameConfig):
        target = pick(state.agent_pos[: config.n_humans], rstate.index)
        return move_toward(robot_pos(state, config), target, config.robot_speed), rstate


@dataclass(frozen=True)
class ToFarthestGoal:
    """Adversarial: go to the goal whose mean distance to the humans is largest (chosen at
    the start), hoping the humans follow or change their goal."""

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> TargetMemory:
        mean = human_goal_distances(state, config).mean(axis=0)
        return TargetMemory(jnp.argmax(mean, axis=0).astype(jnp.int32))

    def act(self, key, rstate: TargetMemory, state: GameState, config: GameConfig):
        target = pick(state.goal_pos, rstate.index)
        return move_toward(robot_pos(state, config), target, config.robot_speed), rstate


@dataclass(frozen=True)
class ToTargetGoal:
    """Cooperative: move straight to the optimal goal g* and stay there."""

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> TargetMemory:
        return TargetMemory(jnp.maximum(task.optimal_goal, 0))

    def act(self, key, rstate: TargetMemory, state: GameState, config: GameConfig):
        target = pick(state.goal_pos, rstate.index)
        return move_toward(robot_pos(state, config), target, config.robot_speed), rstate


@dataclass(frozen=True)
class ToGoalFarthestPlayer:
    """Cooperative: go to the human farthest from g*, to draw it back towards g*."""

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> TargetMemory:
        return TargetMemory(jnp.maximum(task.optimal_goal, 0))

    def act(self, key, rstate: TargetMemory, state: GameState, config: GameConfig):
        d = human_goal_distances(state, config)  # (H, M, *B)
        to_star = pick(jnp.moveaxis(d, 1, 0), rstate.index)  # (H, *B) distance to g*
        far = jnp.argmax(to_star, axis=0).astype(jnp.int32)
        target = pick(state.agent_pos[: config.n_humans], far)
        return move_toward(robot_pos(state, config), target, config.robot_speed), rstate
