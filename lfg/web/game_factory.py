"""Building a new game of a team: its start state, models, robot task, compiled step."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError
from lfg.game import GameConfig, reset, traced
from lfg.game.params import is_settings, structure
from lfg.game.task import draw_task
from lfg.humans import AssignedLeaderHumans, AssignedState
from lfg.planning.task import TaskSpec
from lfg.web.robots import make_robot, make_sim_humans
from lfg.web.settings import TeamConfig
from lfg.web.stepping import advance


@dataclass(frozen=True)
class NewGame:
    """A new game (a batch of one, batch axis last: what every lfg model accepts).

    Attributes:
        config: its rules. key: the key it is played with.
        state, hstate, rstate: the game's, the simulated humans' and the robot's state.
        humans, robot: the simulated-human model and the robot policy (None if absent).
        task: the robot's task as stored with the game: kind, optimal_goal, target_human.
    """

    config: GameConfig
    key: jax.Array
    state: Any
    hstate: Any
    rstate: Any
    humans: Any
    robot: Any
    task: dict[str, Any]


def make_task(team: TeamConfig, key: jax.Array) -> TaskSpec:
    """The robot's task in one game (batch of one): the draw the experiments make
    (`lfg.game.task.draw_task`: g* uniform over the goals for "cooperative", a target
    human for "edge", neither for "adversarial" and "free")."""
    return draw_task(key, team.robot_task, 1, team.n_goals, team.n_humans)


def check_team(team: TeamConfig) -> None:
    """Raise `LfgError` if the team's models cannot be built."""
    if team.robot is not None:
        make_robot(team.robot, team.robot_task, team.model)
    if team.sim_humans:
        make_sim_humans(team.sim_model, team.humans)
    if team.people < 1:
        raise LfgError("people", "a browser game needs at least one person")


def new_game(team: TeamConfig, seed: int, humans_leader: np.ndarray) -> NewGame:
    """A new game of `team` from `seed`; `humans_leader` (H,) are the humans' assigned
    leader columns (what the "assigned" simulated humans follow).

    Also runs one step (compiled on the first call per team) so a team whose models
    fail, fails here, before anyone waits for it.
    """
    config = team.game_config()
    key = jax.random.PRNGKey(seed)
    k0, kh, kr, kt, key = jax.random.split(key, 5)
    state = jax.tree.map(lambda x: x[..., None], reset(k0, config))
    humans = make_sim_humans(team.sim_model, team.humans) if team.sim_humans else None
    robot = make_robot(team.robot, team.robot_task, team.model) if team.robot else None
    hstate = rstate = None
    task = make_task(team, kt)
    if humans is not None:
        if isinstance(humans, AssignedLeaderHumans):
            hstate = AssignedState(leader=jnp.asarray(humans_leader, jnp.int32)[:, None])
        else:
            hstate = humans.init(kh, state, config)
    if robot is not None:
        rstate = robot.init(kr, state, config, task)
    # The humans' numbers traced: presets of one structure share one compiled step.
    humans = traced(humans)
    jax.block_until_ready(
        advance(
            key,
            state,
            hstate,
            rstate,
            np.zeros((team.people, 1), np.int32),
            humans,
            robot,
            config,
            team.people,
        )
    )
    info = {
        "kind": task.kind,
        "optimal_goal": int(task.optimal_goal[0]),
        "target_human": int(task.target_human[0]),
    }
    return NewGame(config, key, state, hstate, rstate, humans, robot, info)


def compile_key(team: TeamConfig) -> tuple:
    """What a team's compiled step depends on: teams with equal keys share it. The game's
    numbers are traced, and so are the simulated humans' where they are registered
    settings (`lfg.game.params`), so only their structures count."""
    sim = make_sim_humans(team.sim_model, team.humans) if team.sim_humans else None
    return (
        structure(team.game_config()),
        team.people,
        structure(sim) if is_settings(sim) else sim,
        team.robot,
        team.robot_task,
        team.model,
    )


class GameFactory:
    """Builds the games of a process; compiles each team's step once, off the clock."""

    def __init__(self) -> None:
        self._warm: dict[tuple, asyncio.Future] = {}

    async def warm(self, team: TeamConfig) -> None:
        """Compile reset and step of a team once, in a thread (never on the clock).

        Concurrent callers for the same team share one compilation.
        """
        k = compile_key(team)
        if k not in self._warm:
            loop = asyncio.get_running_loop()
            leader = np.full(team.n_humans, team.n_humans + int(team.robot is not None), int)
            self._warm[k] = loop.run_in_executor(None, new_game, team, 0, leader)
        await self._warm[k]

    def new(self, team: TeamConfig, seed: int, humans_leader: np.ndarray) -> NewGame:
        """A new game of `team` (call `warm` first: this runs on the caller's thread)."""
        return new_game(team, seed, humans_leader)
