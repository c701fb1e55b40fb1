"""One step of a mixed team: people, simulated humans and the robot act, then the game steps.

Every way of playing a game (whole rollouts, lanes, a live browser game, the PettingZoo
environment, the simulator benchmark) steps through `team_step`, so equal keys and equal
actions give the same games everywhere. The one rule for keys: each step splits its key
into (next key, humans' key, robot's key), whether or not a humans model or a robot policy
is there to use its key.

The first P human slots may be people (actions given from outside: browser players, a
PettingZoo caller); the humans model acts for every human and its actions fill the rest.
The robot's action comes from its policy, or from outside when no policy is given.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.core import step
from lfg.game.state import GameState


class TeamStep(NamedTuple):
    """What one team step returns.

    Attributes:
        key: the key for the next step.
        state: the game after the step.
        hstate, rstate: the humans' and the robot's memories after acting.
        action: (A, *B) int32 every agent's action in this step (as taken, also in games
            already done, where the game ignores it).
        leader: (A, *B) int32 each simulated human's leader column, read after it acted in
            the state before the step; -1 for people and the robot.
    """

    key: jax.Array
    state: GameState
    hstate: Any
    rstate: Any
    action: jax.Array
    leader: jax.Array


def team_step(
    key: jax.Array,
    state: GameState,
    hstate: Any,
    rstate: Any,
    humans: Any,
    robot: Any,
    config: GameConfig,
    people: jax.Array | None = None,
    robot_action: jax.Array | None = None,
) -> TeamStep:
    """One step of every game in `state` (batch axes `B` last).

    Args:
        humans: a `lfg.humans.base.HumanModel`, or None when people play every human.
        robot: a `lfg.planning.policy.RobotPolicy`, or None (no robot, or its action is
            `robot_action`).
        people: (P, *B) int actions of the first P humans, 0 <= P <= H (None: P = 0).
        robot_action: (*B) int the robot's action when `robot` is None.
    Raises `LfgError` when some slot has nobody to act for it.
    """
    h = config.n_humans
    key, kh, kr = jax.random.split(key, 3)
    batch = state.t.shape
    n_people = 0 if people is None else int(people.shape[0])
    if n_people > h:
        raise LfgError("people", f"{n_people} people but the game has {h} humans")
    parts = [] if people is None else [jnp.asarray(people, jnp.int32)]
    lead = [jnp.full((n_people, *batch), -1, jnp.int32)]
    if humans is not None:
        acts, hstate = humans.act(kh, hstate, state, config)
        parts.append(acts[n_people:].astype(jnp.int32))
        lead.append(humans.leaders(hstate, state, config)[n_people:].astype(jnp.int32))
    elif n_people < h:
        raise LfgError("humans", f"{h - n_people} humans have no model and are not people")
    if config.has_robot:
        if robot is not None:
            ra, rstate = robot.act(kr, rstate, state, config)
        elif robot_action is not None:
            ra = robot_action
        else:
            raise LfgError("robot", "the game has a robot but neither a policy nor an action")
        parts.append(jnp.reshape(jnp.asarray(ra, jnp.int32), (1, *batch)))
        lead.append(jnp.full((1, *batch), -1, jnp.int32))
    action = jnp.concatenate(parts, axis=0)
    return TeamStep(
        key, step(state, action, config), hstate, rstate, action, jnp.concatenate(lead, axis=0)
    )
