"""Bodies: every agent is a disc of `GameConfig.body_radius`; moves may not push into another.

Two agents are in contact when their centres are closer than the contact distance
2 * body_radius. The rule, applied to every agent alike (humans, the robot, people in the
browser game), with all agents moving at once:

1. A move that would end within the contact distance of another agent's *current* position,
   and closer to it than before, is not made: that agent stays.
2. If two agents that both moved now end within the contact distance of each other, and
   closer than before, one of them yields and stays: the one whose own move took it
   nearer to where the other stood (a robot that jumps at a walking human yields to it; a
   follower that steps back towards its leader yields to the leader walking on), the
   faster one on a tie, then the higher index. (Cancelling both moves would freeze a pair
   that keeps making the same two moves.)

Afterwards every pair of agents is at least as far apart as the contact distance, or at
least as far apart as it was (`min(contact, before)`): one pass of step 2 suffices, since a
reverted agent is back where every other agent's step-1 check placed it. The game only
cancels moves; choosing a next-best move is the mover's business (simulated humans sidestep,
`lfg.humans.noise.choose_action`), and `blocked_moves` tells a mover which moves step 1
would cancel. See docs/game.md.

All functions are polymorphic in trailing batch axes (see `lfg.game.state`); they are
written with (agents, agents, *batch) broadcasts rather than unrolled loops, which keeps
the compiled step small.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from lfg.game.actions import ACTION_DX, ACTION_DY, N_ACTIONS
from lfg.game.config import GameConfig

# "Closer than before" ignores float noise below this many units.
_CLOSER_TOL = 1e-4


def contact_distance(config: GameConfig) -> float:
    """Centre-to-centre distance below which two agents' bodies overlap."""
    return 2.0 * config.body_radius


def _pairwise(ax, ay, bx, by):
    """(N, K, *B) distances between points a (N, *B) and b (K, *B)."""
    dx = ax[:, None] - bx[None]
    dy = ay[:, None] - by[None]
    return jnp.sqrt(dx * dx + dy * dy)


def resolve_moves(
    old: jax.Array, new: jax.Array, speeds: np.ndarray, config: GameConfig
) -> jax.Array:
    """Positions after the body rule: new (A, 2, *B) with cancelled moves put back to old.

    speeds: (A,) units per step, which decide who yields in step 2 on a tie.
    """
    if config.body_radius <= 0:
        return new
    n = old.shape[0]
    nb = old.ndim - 2
    contact = contact_distance(config)
    eye = jnp.eye(n, dtype=bool).reshape((n, n) + (1,) * nb)
    ox, oy, nx, ny = old[:, 0], old[:, 1], new[:, 0], new[:, 1]
    before = _pairwise(ox, oy, ox, oy)
    # Step 1: against the others' current positions.
    after = _pairwise(nx, ny, ox, oy)
    bad = (after < contact) & (after < before - _CLOSER_TOL) & ~eye
    keep = ~bad.any(axis=1)
    mx, my = jnp.where(keep, nx, ox), jnp.where(keep, ny, oy)
    # Step 2: of two movers that end up inside each other, one yields: the one whose own
    # move took it nearer to where the other stood (closer[i, j]); on a tie the faster,
    # then the higher index.
    between = _pairwise(mx, my, mx, my)
    clash = (between < contact) & (between < before - _CLOSER_TOL) & ~eye
    closer = before - _pairwise(mx, my, ox, oy)
    closer_t = jnp.swapaxes(closer, 0, 1)
    sp = np.asarray(speeds, np.float32)
    idx = np.arange(n)
    tie_yields = (sp[:, None] > sp[None]) | ((sp[:, None] == sp[None]) & (idx[:, None] > idx[None]))
    tie_yields = jnp.asarray(tie_yields).reshape((n, n) + (1,) * nb)
    yields = (closer > closer_t + _CLOSER_TOL) | (
        (jnp.abs(closer - closer_t) <= _CLOSER_TOL) & tie_yields
    )
    revert = (clash & yields).any(axis=1)
    fx, fy = jnp.where(revert, ox, mx), jnp.where(revert, oy, my)
    return jnp.stack([fx, fy], axis=1)


def blocked_moves(
    agent_pos: jax.Array,
    speeds: np.ndarray,
    config: GameConfig,
    only: jax.Array | None = None,
) -> jax.Array:
    """(N, 5, *B) bool: which actions of agents 0..N-1 would not move them.

    A move is blocked when step 1 of the rule would cancel it, or when the agent stands at
    the canvas edge it walks into (a sidestep into the wall is no sidestep).

    agent_pos: (A, 2, *B) every agent's current position; speeds: (N,) units per step of the
    agents asked about (the first N agents); only: optional (N, A, *B) bool, the other agents
    to count (default all). Stay is never blocked. Positions are clipped to the canvas as
    `step` does.
    """
    n = len(speeds)
    a = agent_pos.shape[0]
    nb = agent_pos.ndim - 2
    x, y = agent_pos[:, 0], agent_pos[:, 1]
    shape = (n, N_ACTIONS) + (1,) * nb
    dx = jnp.asarray(ACTION_DX[None] * np.asarray(speeds, np.float32)[:, None]).reshape(shape)
    dy = jnp.asarray(ACTION_DY[None] * np.asarray(speeds, np.float32)[:, None]).reshape(shape)
    nx = jnp.clip(x[:n, None] + dx, 0.0, config.canvas)  # (N, 5, *B)
    ny = jnp.clip(y[:n, None] + dy, 0.0, config.canvas)
    stuck = (nx == x[:n, None]) & (ny == y[:n, None])
    moving = jnp.asarray(ACTION_DX != 0) | jnp.asarray(ACTION_DY != 0)
    stuck = stuck & moving.reshape((1, N_ACTIONS) + (1,) * nb)
    if config.body_radius <= 0:
        return stuck
    contact = contact_distance(config)
    ex, ey = x[None, None], y[None, None]  # (1, 1, A, *B)
    after = jnp.sqrt((nx[:, :, None] - ex) ** 2 + (ny[:, :, None] - ey) ** 2)  # (N, 5, A, *B)
    bx, by = x[:n, None], y[:n, None]
    before = jnp.sqrt((bx - x[None]) ** 2 + (by - y[None]) ** 2)[:, None]  # (N, 1, A, *B)
    hit = (after < contact) & (after < before - _CLOSER_TOL)
    other = ~jnp.eye(n, a, dtype=bool).reshape((n, 1, a) + (1,) * nb)
    hit = hit & other
    if only is not None:
        hit = hit & only[:, None]
    return stuck | hit.any(axis=2)
