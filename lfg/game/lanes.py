"""Play a batch of games in a few lanes: a finished game's lane takes the next game.

`play` steps every game of a batch until the last one ends, so one game that runs to the
step limit keeps the whole batch computing: in the tables' cells the mean game lasts about
a quarter to a third of the longest one, and the robot's model is most of a step's cost.
`play_lanes` keeps `lanes` games in play at once and, at every `chunk`-step boundary, puts
the next unplayed game into each lane whose game has ended. The compiled step has the
lanes' shape whatever the number of games, and a game's steps are computed while it lasts
(plus at most `chunk` - 1 steps), not for as long as the longest game.

A game plays exactly as it would in `play` (the same final state, bit for bit, tested; but
for `agent_vel`, the last move, which `play` zeroes in a finished game at its next step
and so keeps only for the games that end on its last step) when the humans and the robot
allow it, which each says by its `lane_period`:

- its act draws no random numbers (it may in `init`, which runs on the whole batch first,
  as in `play`), and reads nothing of other games;
- its memory is per game, but for scalar counters shared by the batch that it reads only
  modulo `lane_period` steps (the leadership model's down-sampling clock, for example).

Refills happen on multiples of `chunk`, a multiple of every period, so a fresh game starts
with the shared counters in the phase it would start with alone. A model without a
`lane_period` (or with None) cannot play in lanes.
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError, check_int
from lfg.game.config import GameConfig
from lfg.game.rollout import play_chunk, play_start, sweep_chunk, sweep_start
from lfg.game.state import GameState
from lfg.game.task import TaskSpec

# Games in play at once. Measured on cooperative 4:5 with LFG_closest_pursuer (100 games):
# 16, 32 and 50 lanes played equally fast, 45 % faster than all 100 games at once
# (docs/reproduction.md, "Cooperative cells in lanes").
LANES = 30


def lane_period(*models: Any) -> int | None:
    """The steps lane refills must be a multiple of for all `models` (None: some model
    cannot play in lanes). A model says so by its `lane_period` (int or None)."""
    periods = [getattr(m, "lane_period", None) for m in models if m is not None]
    if any(p is None for p in periods):
        return None
    return math.lcm(*periods) if periods else 1


def _batch_axes(tree: Any, probe: Any) -> tuple[int | None, ...]:
    """For each leaf of `tree` (G games), the axis whose size grows in `probe` (G + 1
    games), or None for a leaf shared by the batch."""
    axes = []
    for a, b in zip(jax.tree.leaves(tree), jax.tree.leaves(probe), strict=True):
        diff = [i for i, (x, y) in enumerate(zip(a.shape, b.shape, strict=True)) if x != y]
        if len(diff) > 1:
            raise LfgError("memory", f"a memory leaf of shape {a.shape} has several game axes")
        axes.append(diff[0] if diff else None)
    return tuple(axes)


def _grown(tree: Any, n: int) -> Any:
    """Shape structs of `tree` (a batch-last state or a task, G games) with n games."""

    def one(x):
        if x.ndim == 0:
            return jax.ShapeDtypeStruct(x.shape, x.dtype)
        return jax.ShapeDtypeStruct(x.shape[:-1] + (n,), x.dtype)

    return jax.tree.map(one, tree)


def _take(leaves, axes, idx):
    return [
        x if ax is None else jnp.take(x, idx, axis=ax) for x, ax in zip(leaves, axes, strict=True)
    ]


def _gather_games(full, axes, idx):
    """The games `idx` of `full`."""
    leaves, tree = jax.tree.flatten(full)
    return jax.tree.unflatten(tree, _take(leaves, axes, idx))


# One program each, not one per leaf; the sweep's map them over its points.
_gather = eqx.filter_jit(_gather_games)


@eqx.filter_jit
def _gather_points(full, axes, idx):
    return jax.vmap(lambda f, i: _gather_games(f, axes, i))(full, idx)


def _refill_games(lane, full, finals, axes, lane_game, replace, new_game):
    """Write the lanes' finished games into `finals` (G games, batch last; lane l holds
    game `lane_game[l]`) and start game `new_game[l]` in each lane l where `replace[l]`.

    lane, full: (state, hstate, rstate) of the L lanes and of all G games at their start;
    axes: the game axis of each leaf of both (None: shared, the lane's value is kept).
    """
    state = lane[0]
    done = state.done
    old = jax.tree.map(lambda f: jnp.take(f, lane_game, axis=-1), finals)
    keep = jax.tree.map(lambda s, o: jnp.where(done, s, o), state, old)
    finals = jax.tree.map(lambda f, k: f.at[..., lane_game].set(k), finals, keep)
    leaves, tree = jax.tree.flatten(lane)
    fresh = _take(jax.tree.leaves(full), axes, new_game)
    out = []
    for x, f, ax in zip(leaves, fresh, axes, strict=True):
        if ax is None:
            out.append(x)
            continue
        shape = [1] * x.ndim
        shape[ax] = x.shape[ax]
        out.append(jnp.where(replace.reshape(shape), f, x))
    return jax.tree.unflatten(tree, out), finals


_refill = eqx.filter_jit(_refill_games)


@eqx.filter_jit
def _refill_points(lane, full, finals, axes, lane_game, replace, new_game):
    def one(lane, full, finals, lane_game, replace, new_game):
        return _refill_games(lane, full, finals, axes, lane_game, replace, new_game)

    return jax.vmap(one)(lane, full, finals, lane_game, replace, new_game)


def _lane_chunk(state: GameState, humans: Any, robot: Any, lanes: int, chunk: int) -> int:
    """Check what lanes need; the steps between refills (`chunk` rounded up to a multiple
    of the models' `lane_period`)."""
    if state.t.ndim != 1:
        raise LfgError("state", "play_lanes takes a batch-last state with one batch axis")
    check_int(lanes, "lanes")
    check_int(chunk, "chunk")
    period = lane_period(humans, robot)
    if period is None:
        raise LfgError(
            "humans/robot",
            "a model draws random numbers while playing or reads other games (its "
            "lane_period is None): play it with `play`",
        )
    return -(-chunk // period) * period


def _next_games(done: np.ndarray, lane_game: np.ndarray, nxt: int, g: int):
    """Which lanes (of one batch) take the next unplayed games: (replace (L,) bool, the new
    lane_game, the new next game index), lanes in order until the G games run out."""
    lane_game = lane_game.copy()
    replace = np.zeros(len(lane_game), bool)
    for i in np.flatnonzero(done)[: max(0, g - nxt)]:
        replace[i] = True
        lane_game[i] = nxt
        nxt += 1
    return replace, lane_game, nxt


def _memory_axes(
    full: Any, state: GameState, config: GameConfig, humans: Any, robot: Any, task: TaskSpec
) -> tuple[int | None, ...]:
    """The game axis of each leaf of `full` = (state, hstate, rstate) of the G games of
    `state` (None: a leaf shared by the batch), read off the models' memories for G + 1."""
    g = int(state.t.shape[0])
    grown = _grown(state, g + 1)
    key = jax.random.key(0)  # shapes only
    probe = (
        grown,
        jax.eval_shape(lambda s: humans.init(key, s, config), grown),
        None
        if robot is None
        else jax.eval_shape(lambda s, t: robot.init(key, s, config, t), grown, _grown(task, g + 1)),
    )
    return _batch_axes(full, probe)


def _lanes_loop(advance, refill, key, lane, finals, lane_game: np.ndarray, g: int):
    """Step the lanes until every game has ended; returns `finals`.

    lane_game: (P, L) the game each lane of each of P batches holds (games 0..L-1 first);
    advance(key, lane) -> (key, lane) plays one chunk; refill(lane, finals, held, replace,
    new) -> (lane, finals) writes the finished games held (P, L) and starts game new[p, l]
    where replace[p, l]. Each batch's lanes take its next games, in lane order.
    """
    n_points, n_lanes = lane_game.shape
    nxt = [n_lanes] * n_points
    written = np.zeros(lane_game.shape, bool)  # the lane's game is done and in `finals`
    while True:
        key, lane = advance(key, lane)
        done = np.asarray(lane[0].done).reshape(lane_game.shape)
        if not (done & ~written).any():
            continue
        held = lane_game
        replace = np.zeros_like(written)
        lane_game = lane_game.copy()
        for p in range(n_points):
            replace[p], lane_game[p], nxt[p] = _next_games(done[p], held[p], nxt[p], g)
        lane, finals = refill(lane, finals, held, replace, lane_game)
        written = done & ~replace
        if written.all():
            return finals


def play_lanes(
    key: jax.Array,
    state: GameState,
    config: GameConfig,
    humans: Any,
    robot: Any = None,
    task: TaskSpec | None = None,
    lanes: int = LANES,
    chunk: int = 10,
) -> GameState:
    """Every game of `state` (G games, one batch axis, last) played to its end in `lanes`
    lanes; returns the final states of all G games, in order (as `play(...).final`, but
    for `agent_vel`: see the module's docstring).

    chunk: steps between refills, rounded up to a multiple of the models' `lane_period`.
    Raises `LfgError` if a model cannot play in lanes.
    """
    chunk = _lane_chunk(state, humans, robot, lanes, chunk)
    g = int(state.t.shape[0])
    # The same keys and start memories as `play`, for the whole batch at once.
    start = play_start(key, state, config, humans, robot, task=task)
    full = (state, start.hstate, start.rstate)
    axes = _memory_axes(full, state, config, humans, robot, start.task)
    lane_game = np.arange(min(lanes, g))[None]  # (1, L)

    def advance(key, lane):
        key, s, h, r, _ = play_chunk(key, *lane, start.humans, start.robot, start.config, chunk)
        return key, (s, h, r)

    def refill(lane, finals, held, replace, new):
        return _refill(
            lane, full, finals, axes, jnp.asarray(held[0]), jnp.asarray(replace[0]),
            jnp.asarray(new[0]),
        )  # fmt: skip

    lane = _gather(full, axes, jnp.asarray(lane_game[0]))
    return _lanes_loop(advance, refill, start.key, lane, state, lane_game, g)


def play_sweep_lanes(
    key: jax.Array,
    state: GameState,
    config: GameConfig,
    humans: Any,
    robot: Any = None,
    task: TaskSpec | None = None,
    lanes: int = LANES,
    chunk: int = 10,
) -> GameState:
    """`lfg.game.rollout.play_sweep` in lanes: each of the P points plays its G games in
    `lanes` lanes of its own, all points in one compiled program, and a point's finished
    game's lane takes that point's next game. Returns the (P,)-leading final states of
    `play_sweep` (but for `agent_vel`, as `play_lanes`); the models must allow lanes.
    """
    chunk = _lane_chunk(state, humans, robot, lanes, chunk)
    g = int(state.t.shape[0])
    start = sweep_start(key, state, config, humans, robot, task)
    full = (start.states, start.hstate, start.rstate)
    n_points = int(start.states.t.shape[0])
    # A leaf's game axis, read on one point's trees (as `play_lanes` reads them).
    first = lambda tree: jax.tree.map(lambda x: x[0], tree)  # noqa: E731
    game = config if start.config_axis is None else first(config)
    axes = _memory_axes(first(full), state, game, first(humans), robot, start.task)
    lane_game = np.tile(np.arange(min(lanes, g)), (n_points, 1))  # (P, L)

    def advance(key, lane):
        key, s, h, r = sweep_chunk(
            key, *lane, humans, start.robot, start.config, chunk, start.config_axis
        )
        return key, (s, h, r)

    def refill(lane, finals, held, replace, new):
        return _refill_points(
            lane, full, finals, axes, jnp.asarray(held), jnp.asarray(replace), jnp.asarray(new)
        )

    lane = _gather_points(full, axes, jnp.asarray(lane_game))
    return _lanes_loop(advance, refill, start.key, lane, start.states, lane_game, g)
