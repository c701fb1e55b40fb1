"""`lead_from_ahead`: a scripted leader (ours), a baseline without a model.

It plays the planner's closed-loop lead macro (`plan_lead.LeadMacro`) at every step: it
gets ahead of a human and walks on, turning the human away from its nearest goal (in the
cooperative task: towards g*). The human is the task's (edge task) or, where the task names
none (adversarial, cooperative), the human nearest the robot, chosen again every step. It
reads only positions and their smoothed history. It shows what leading alone achieves,
and so how much of what the model-based planners achieve is theirs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.state import GameState
from lfg.planning.motion import batch_first_positions, closest_human, pick_rows
from lfg.planning.plan_lead import LeadMacro, lead_point
from lfg.planning.task import TaskSpec


class LeadMemory(eqx.Module):
    """task: the task (its human, and where to lead: `plan_lead.lead_point`); vel:
    (G, A, 2) the agents' smoothed velocities."""

    task: TaskSpec
    vel: jax.Array

    @property
    def given(self) -> jax.Array:
        """(G,) int32 the task's human (-1: none, lead the nearest)."""
        return jnp.broadcast_to(self.task.target_human, self.vel.shape[:1]).astype(jnp.int32)


@dataclass(frozen=True)
class LeadRobot:
    """Always the lead macro, on `task.target_human`, or on the human nearest the robot
    where the task names none; towards `task.optimal_goal` where the task names one.

    Attributes:
        macro: the lead macro's settings.
        vel_decay: weight of the newest step in the target's velocity estimate (as the
            planner's `vel_decay`).
    """

    macro: LeadMacro = field(default_factory=LeadMacro)
    vel_decay: float = 0.2
    # `lfg.game.lanes`: no random draws, and its clock is each game's own step.
    lane_period = 1

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> LeadMemory:
        if state.t.ndim != 1:
            raise LfgError("state", "lead_from_ahead takes a batch-last state with one batch axis")
        g, a = state.t.shape[0], state.agent_pos.shape[0]
        return LeadMemory(task, jnp.zeros((g, a, 2), jnp.float32))

    def act(self, key, rs: LeadMemory, state: GameState, config: GameConfig):
        pos = batch_first_positions(state)  # (G, A, 2)
        vel = (1 - self.vel_decay) * rs.vel + self.vel_decay * jnp.moveaxis(state.agent_vel, -1, 0)
        target = jnp.where(rs.given >= 0, rs.given, closest_human(pos, config))
        goals = jnp.moveaxis(state.goal_pos, -1, 0)
        alive = jnp.moveaxis(state.goal_alive, -1, 0)
        action = self.macro.action(
            pos[:, config.robot_index],
            pick_rows(pos, target),
            pick_rows(vel, target),
            goals,
            alive,
            state.t,
            lead_point(rs.task, goals),
        )
        return action, LeadMemory(rs.task, vel)
