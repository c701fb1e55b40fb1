"""Play whole games: a human model and an optional robot policy, batched and jitted."""

from __future__ import annotations

from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.params import traced
from lfg.game.state import GameState
from lfg.game.task import TaskSpec, free_task
from lfg.game.team import team_step


class Trajectory(eqx.Module):
    """A recorded batch of games (time first, then entities, batch axes last).

    Attributes (R recorded states = steps + 1):
        agent_pos: (R, A, 2, *B) float32.
        action: (R, A, *B) int32 action taken in that state; -1 once the game is done.
        leader: (R, A, *B) int32 ground-truth leader column; -1 for the robot.
        goal_alive: (R, M, *B) bool.
        length: (*B) int32 number of valid records (the final state included).
        final: the state after the last step.
    """

    agent_pos: jax.Array
    action: jax.Array
    leader: jax.Array
    goal_alive: jax.Array
    length: jax.Array
    final: GameState


@eqx.filter_jit
def play_chunk(key, state, hstate, rstate, humans, robot, config: GameConfig, n_steps: int):
    """`n_steps` steps of every game: (key, state, hstate, rstate, records), where records
    are (agent_pos, action, leader, goal_alive), each with a leading (n_steps,) time axis."""

    # filter_jit: settings objects are static, a policy's arrays (model weights) are traced.
    def one(carry, _):
        state, hstate, rstate, key = carry
        ts = team_step(key, state, hstate, rstate, humans, robot, config)
        rec = (
            state.agent_pos,
            jnp.where(state.done, -1, ts.action),
            ts.leader,
            state.goal_alive,
        )
        return (ts.state, ts.hstate, ts.rstate, ts.key), rec

    (state, hstate, rstate, key), rec = jax.lax.scan(
        one, (state, hstate, rstate, key), None, length=n_steps
    )
    return key, state, hstate, rstate, rec


class PlayStart(NamedTuple):
    """What a rollout starts from: the humans', the robot's and the play key, the task, the
    models' memories, and the humans, robot and game settings to play (`traced`: one
    compiled program for every value of their numbers). `play`, `play_sweep` and
    `lfg.game.lanes.play_lanes` start alike."""

    kh: jax.Array
    kr: jax.Array
    key: jax.Array
    task: TaskSpec
    hstate: Any
    rstate: Any
    humans: Any
    robot: Any
    config: GameConfig


def start_keys(key: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The one split of a rollout's key: (humans' init key, robot's init key, play key)."""
    kh, kr, key = jax.random.split(key, 3)
    return kh, kr, key


def play_start(
    key: jax.Array,
    state: GameState,
    config: GameConfig,
    humans: Any,
    robot: Any = None,
    hstate: Any = None,
    rstate: Any = None,
    task: TaskSpec | None = None,
) -> PlayStart:
    """Check that a robot game has a policy, split `key` into (humans', robot's, play) keys
    and fill in the defaults: `free_task` and each model's `init` memory."""
    if config.has_robot and robot is None:
        raise LfgError("robot", "the configuration has a robot but no robot policy was given")
    kh, kr, key = start_keys(key)
    if hstate is None:
        hstate = humans.init(kh, state, config)
    if task is None:
        task = free_task(state.t.shape)
    if rstate is None and robot is not None:
        rstate = robot.init(kr, state, config, task)
    return PlayStart(
        kh, kr, key, task, hstate, rstate, traced(humans), traced(robot), traced(config)
    )


def play(
    key: jax.Array,
    state: GameState,
    config: GameConfig,
    humans: Any,
    robot: Any = None,
    hstate: Any = None,
    rstate: Any = None,
    task: TaskSpec | None = None,
    chunk: int = 100,
) -> Trajectory:
    """Play every game of `state` (batch axes last) to the end or `config.max_steps`.

    Args:
        humans: a `lfg.humans.base.HumanModel` (hashable settings object).
        robot: a `lfg.planning.policy.RobotPolicy`; required when `config.has_robot`.
        hstate, rstate: the models' memories; default `init(...)` from split keys.
        task: the robot's `lfg.game.task.TaskSpec` (default: no task).
        chunk: steps per jitted scan; play stops early once every game is done.
    """
    start = play_start(key, state, config, humans, robot, hstate, rstate, task)
    key, hstate, rstate = start.key, start.hstate, start.rstate
    recs = []
    left = config.max_steps - int(jnp.min(state.t))
    while left > 0 and not bool(jnp.all(state.done)):
        n = min(chunk, left)
        key, state, hstate, rstate, rec = play_chunk(
            key, state, hstate, rstate, start.humans, start.robot, start.config, n
        )
        recs.append(rec)
        left -= n
    last_lead = humans.leaders(hstate, state, config)
    if config.has_robot:
        last_lead = jnp.concatenate(
            [last_lead, jnp.full((1,) + last_lead.shape[1:], -1, last_lead.dtype)]
        )
    final_rec = (
        state.agent_pos[None],
        jnp.full((1, config.n_agents) + state.t.shape, -1, jnp.int32),
        last_lead[None],
        state.goal_alive[None],
    )
    parts = [jnp.concatenate([r[i] for r in recs] + [final_rec[i]], axis=0) for i in range(4)]
    # Records past a game's end repeat its final state; `length` marks the valid prefix.
    return Trajectory(
        agent_pos=parts[0],
        action=parts[1],
        leader=parts[2],
        goal_alive=parts[3],
        length=state.t + 1,
        final=state,
    )


@eqx.filter_jit
def sweep_chunk(
    key, state, hstate, rstate, humans, robot, config: GameConfig, n_steps: int, config_axis
):
    """`n_steps` team steps of every game under each of P settings (leading axes (P,) on
    state, hstate, rstate, the humans' parameters and, when `config_axis` is 0, the game's);
    the key is shared by all P."""

    def one_setting(state, hstate, rstate, humans, config):
        def one(carry, _):
            state, hstate, rstate, key = carry
            ts = team_step(key, state, hstate, rstate, humans, robot, config)
            return (ts.state, ts.hstate, ts.rstate, ts.key), None

        (state, hstate, rstate, k), _ = jax.lax.scan(
            one, (state, hstate, rstate, key), None, length=n_steps
        )
        return k, state, hstate, rstate

    # The key depends on no setting: one key comes out, as in `play_chunk`.
    return jax.vmap(one_setting, in_axes=(0, 0, 0, 0, config_axis), out_axes=(None, 0, 0, 0))(
        state, hstate, rstate, humans, config
    )


def _stacked_points(tree: Any, name: str) -> int | None:
    """P when every parameter of `tree` has a leading (P,) axis (`stack_settings`), None
    when none has one; else an `LfgError` naming `name`."""
    dims = [jnp.ndim(x) for x in jax.tree.leaves(tree)]
    if dims and all(d == 1 for d in dims):
        return int(jax.tree.leaves(tree)[0].shape[0])
    if all(d == 0 for d in dims):
        return None
    raise LfgError(name, "play_sweep takes settings stacked by stack_settings")


class SweepStart(NamedTuple):
    """What a sweep starts from (`play_sweep`, `lfg.game.lanes.play_sweep_lanes`): the play
    key, the task, every point's state and memories (leading (P,) axes), the traced
    humans, robot and game settings, and `config_axis` (0: one game setting per point,
    None: one for all)."""

    key: jax.Array
    task: TaskSpec
    states: GameState
    hstate: Any
    rstate: Any
    humans: Any
    robot: Any
    config: GameConfig
    config_axis: int | None


def sweep_start(
    key: jax.Array,
    state: GameState,
    config: GameConfig,
    humans: Any,
    robot: Any = None,
    task: TaskSpec | None = None,
) -> SweepStart:
    """Check a sweep's settings (see `play_sweep`), split `key` as `play_start` does and
    start every point's memories as `play` would start them."""
    n_points = _stacked_points(humans, "humans")
    if n_points is None:
        raise LfgError("humans", "play_sweep takes settings stacked by stack_settings")
    n_configs = _stacked_points(config, "config")
    if n_configs not in (None, n_points):
        raise LfgError("config", f"{n_configs} stacked game settings for {n_points} humans")
    if config.has_robot and robot is None:
        raise LfgError("robot", "the configuration has a robot but no robot policy was given")
    kh, kr, key = start_keys(key)
    task = free_task(state.t.shape) if task is None else task
    axis = None if n_configs is None else 0
    game = traced(config)

    def per_point(tree: Any) -> Any:
        return jax.tree.map(lambda x: jnp.broadcast_to(x, (n_points, *jnp.shape(x))), tree)

    hstate = jax.vmap(lambda h, c: h.init(kh, state, c), in_axes=(0, axis))(humans, game)
    if robot is None:
        rstate = None
    elif axis is None:
        rstate = per_point(robot.init(kr, state, config, task))
    else:
        rstate = jax.vmap(lambda c: robot.init(kr, state, c, task))(game)
    return SweepStart(
        key, task, per_point(state), hstate, rstate, humans, traced(robot), game, axis
    )


def play_sweep(
    key: jax.Array,
    state: GameState,
    config: GameConfig,
    humans: Any,
    robot: Any = None,
    task: TaskSpec | None = None,
    chunk: int = 100,
) -> GameState:
    """The final states of every game of `state` under each of P settings of one
    structure, in one compiled program (a sweep).

    humans: settings stacked by `lfg.game.params.stack_settings` (parameters of shape
    (P,)). config: one `GameConfig` for every point, or P of one structure stacked the same
    way (body radii other than 0, speeds, radii; the counts are the state's). Every point
    plays the same games with the same keys as `play` would give it (paired), so the point
    k of the result is `play(key, state, config_k, humans_k, ...).final` up to the rounding
    of a batched program. Returns a `GameState` with a leading (P,) axis.
    """
    start = sweep_start(key, state, config, humans, robot, task)
    key, states, hstate, rstate = start.key, start.states, start.hstate, start.rstate
    left = config.max_steps - int(jnp.min(state.t))
    while left > 0 and not bool(jnp.all(states.done)):
        n = min(chunk, left)
        key, states, hstate, rstate = sweep_chunk(
            key, states, hstate, rstate, humans, start.robot, start.config, n, start.config_axis
        )
        left -= n
    return states
