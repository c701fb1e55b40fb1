"""Pure reset and step functions of the pursuit-evasion game (paper Sec. II, Sec. V)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError
from lfg.game.actions import (  # noqa: F401  (re-exported: the action codes live here too)
    ACTION_DX,
    ACTION_DY,
    ACTION_NAMES,
    DOWN,
    LEFT,
    N_ACTIONS,
    RIGHT,
    STAY,
    UP,
    Action,
)
from lfg.game.bodies import resolve_moves
from lfg.game.config import GameConfig
from lfg.game.fuse import once
from lfg.game.state import GameState, batch_last

_PLACEMENT_TRIES = 64


def agent_speeds(config: GameConfig) -> np.ndarray | jax.Array:
    """(A,) float32 units per step: humans then the robot. A NumPy constant for plain
    settings (no device work at the Python edge), an array of the traced speeds else."""
    speeds = (config.human_speed, config.robot_speed)
    xp = jnp if any(isinstance(v, jax.Array) for v in speeds) else np
    s = xp.full(config.n_agents, config.human_speed, xp.float32)
    if config.has_robot:
        s = xp.where(xp.arange(config.n_agents) == config.robot_index, config.robot_speed, s)
    return s.astype(xp.float32)


def _trail(x: np.ndarray | jax.Array, ndim: int) -> jax.Array:
    """Reshape a per-entity vector (K,) to (K, 1, ..., 1) with `ndim` trailing axes."""
    return jnp.reshape(jnp.asarray(x), (-1,) + (1,) * ndim)


def make_state(agent_pos, goal_pos, config: GameConfig) -> GameState:
    """A fresh state of one game from explicit positions (validated).

    Args:
        agent_pos: (A, 2) positions of humans then the robot.
        goal_pos: (M, 2) goal positions.
    """
    a = np.asarray(agent_pos, np.float32)
    g = np.asarray(goal_pos, np.float32)
    if a.shape != (config.n_agents, 2):
        raise LfgError("agent_pos", f"expected shape ({config.n_agents}, 2), got {a.shape}")
    if g.shape != (config.n_goals, 2):
        raise LfgError("goal_pos", f"expected shape ({config.n_goals}, 2), got {g.shape}")
    for name, p in (("agent_pos", a), ("goal_pos", g)):
        if not np.isfinite(p).all() or (p < 0).any() or (p > config.canvas).any():
            raise LfgError(name, f"positions must lie inside the canvas [0, {config.canvas}]")
    m = config.n_goals
    return GameState(
        agent_pos=jnp.asarray(a),
        agent_vel=jnp.zeros_like(jnp.asarray(a)),
        goal_pos=jnp.asarray(g),
        goal_alive=jnp.ones((m,), bool),
        captured_at=jnp.full((m,), -1, jnp.int32),
        first_captured=jnp.asarray(-1, jnp.int32),
        t=jnp.asarray(0, jnp.int32),
        done=jnp.asarray(False),
    )


def sample_positions(key: jax.Array, n: int, config: GameConfig) -> jax.Array:
    """(n, 2) random positions, pairwise at least `min_separation` apart where possible.

    Entities are placed one at a time; each takes the first of 64 uniform candidates that
    keeps the separation (or, if none does, the candidate farthest from the others), so
    the cost is fixed and the result is a pure function of the key.
    """
    lo, hi = config.margin, config.canvas - config.margin
    cand = jax.random.uniform(key, (n, _PLACEMENT_TRIES, 2), minval=lo, maxval=hi)
    index = jnp.arange(n)

    def place(e: jax.Array, placed: jax.Array) -> jax.Array:
        # Distances to the entities placed so far (the others masked): one loop body, not
        # n unrolled copies, which compiled in seconds per game shape.
        d = jnp.linalg.norm(cand[e][:, None, :] - placed[None, :, :], axis=-1)  # (tries, n)
        dmin = jnp.where(index[None, :] < e, d, jnp.inf).min(axis=1)
        ok = dmin >= config.min_separation
        pick = jnp.where(ok.any(), jnp.argmax(ok), jnp.argmax(dmin))
        return placed.at[e].set(cand[e, pick])

    placed = jnp.zeros((n, 2), jnp.float32)
    if n == 0:
        return placed
    return jax.lax.fori_loop(1, n, place, placed.at[0].set(cand[0, 0]))


@eqx.filter_jit
def reset(key: jax.Array, config: GameConfig) -> GameState:
    """A new game with random agent and goal positions (paper Sec. V: random starts)."""
    pos = sample_positions(key, config.n_agents + config.n_goals, config)
    a, m = config.n_agents, config.n_goals
    return GameState(
        agent_pos=pos[:a],
        agent_vel=jnp.zeros((a, 2), jnp.float32),
        goal_pos=pos[a:],
        goal_alive=jnp.ones((m,), bool),
        captured_at=jnp.full((m,), -1, jnp.int32),
        first_captured=jnp.asarray(-1, jnp.int32),
        t=jnp.asarray(0, jnp.int32),
        done=jnp.asarray(False),
    )


@eqx.filter_jit
def reset_batch(key: jax.Array, config: GameConfig, n_games: int) -> GameState:
    """`n_games` independent games, batch axis last: game b uses `split(key, n)[b]`."""
    keys = jax.random.split(key, n_games)
    return batch_last(jax.vmap(lambda k: reset(k, config))(keys))


def agents_near_goals(state: GameState, config: GameConfig) -> jax.Array:
    """(A, M, *B) bool: agent within `capture_radius` of goal."""
    d = state.agent_pos[:, None, :] - state.goal_pos[None, :, :]
    return (d[:, :, 0] ** 2 + d[:, :, 1] ** 2) <= config.capture_radius**2


@eqx.filter_jit
def step(state: GameState, actions: jax.Array, config: GameConfig) -> GameState:
    """Advance every game by one step.

    Args:
        state: the current state (one game or a batch-last batch).
        actions: (A, *B) int in 0..4 (stay, up, down, left, right).
    Returns the next state; games already done are returned unchanged. Moves into another
    agent's body are cancelled (`lfg.game.bodies`).
    """
    nb = actions.ndim - 1
    speed = _trail(agent_speeds(config), nb)
    actions = jnp.clip(actions, 0, N_ACTIONS - 1)
    # Computed once: else the x and the y move each repeat the policy that chose them.
    a = once(actions, N_ACTIONS)
    # Selects, not a table gather: they fuse on a batch-last batch.
    dx = jnp.where(a == LEFT, -1.0, jnp.where(a == RIGHT, 1.0, 0.0)) * speed
    dy = jnp.where(a == UP, 1.0, jnp.where(a == DOWN, -1.0, 0.0)) * speed
    x = state.agent_pos[:, 0]
    y = state.agent_pos[:, 1]
    live = ~state.done
    nx = jnp.where(live, jnp.clip(x + dx, 0.0, config.canvas), x)
    ny = jnp.where(live, jnp.clip(y + dy, 0.0, config.canvas), y)
    pos = resolve_moves(state.agent_pos, jnp.stack([nx, ny], axis=1), agent_speeds(config), config)
    vel = pos - state.agent_pos

    moved = GameState(
        agent_pos=pos,
        agent_vel=vel,
        goal_pos=state.goal_pos,
        goal_alive=state.goal_alive,
        captured_at=state.captured_at,
        first_captured=state.first_captured,
        t=state.t,
        done=state.done,
    )
    near = agents_near_goals(moved, config)
    if config.has_robot and not config.robot_captures:
        near = near.at[config.robot_index].set(False)
    count = near.sum(axis=0)
    captured_now = state.goal_alive & (count >= config.needed) & live
    alive = state.goal_alive & ~captured_now
    t = jnp.where(live, state.t + 1, state.t)
    captured_at = jnp.where(captured_now, t, state.captured_at)
    any_now = captured_now.any(axis=0)
    first = jnp.where(
        (state.first_captured < 0) & any_now,
        jnp.argmax(captured_now, axis=0).astype(jnp.int32),
        state.first_captured,
    )
    ended = ~alive.any(axis=0) | (t >= config.max_steps)
    if config.end_on == "first":
        ended = ended | any_now
    return GameState(
        agent_pos=pos,
        agent_vel=vel,
        goal_pos=state.goal_pos,
        goal_alive=alive,
        captured_at=captured_at,
        first_captured=first,
        t=t,
        done=state.done | ended,
    )
