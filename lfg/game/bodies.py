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
from lfg.game.fuse import once
from lfg.game.params import is_zero

# "Closer than before" ignores float noise below this many units.
_CLOSER_TOL = 1e-4


def contact_distance(config: GameConfig) -> float | jax.Array:
    """Centre-to-centre distance below which two agents' bodies overlap."""
    return 2.0 * config.body_radius


def has_bodies(config: GameConfig) -> bool:
    """Whether the body rule is compiled in: a body radius not known to be 0 (structure)."""
    return not is_zero(config.body_radius)


def _pairwise(ax, ay, bx, by):
    """(N, K, *B) distances between points a (N, *B) and b (K, *B)."""
    dx = ax[:, None] - bx[None]
    dy = ay[:, None] - by[None]
    return jnp.sqrt(dx * dx + dy * dy)


def resolve_moves(
    old: jax.Array, new: jax.Array, speeds: jax.Array, config: GameConfig
) -> jax.Array:
    """Positions after the body rule: new (A, 2, *B) with cancelled moves put back to old.

    speeds: (A,) units per step, which decide who yields in step 2 on a tie.
    """
    if not has_bodies(config):
        return new
    n = old.shape[0]
    nb = old.ndim - 2
    contact = contact_distance(config)
    ox, oy, nx, ny = old[:, 0], old[:, 1], new[:, 0], new[:, 1]
    # Row j of each (A, A, *B) matrix [i, j] is one (A, *B) array over i: XLA fuses these
    # into vectorised passes, where broadcasts to (A, A, *B) plus transposes were slower.
    # Self pairs (i == j) are computed and masked out, as before.
    other = [jnp.asarray(np.arange(n) != j).reshape((n,) + (1,) * nb) for j in range(n)]
    before = [_dist(ox, oy, ox[j], oy[j]) for j in range(n)]
    # Step 1: against the others' current positions.
    after = [_dist(nx, ny, ox[j], oy[j]) for j in range(n)]
    keep = once(
        ~_any(
            (after[j] < contact) & (after[j] < before[j] - _CLOSER_TOL) & other[j] for j in range(n)
        )
    )
    mx, my = jnp.where(keep, nx, ox), jnp.where(keep, ny, oy)
    # Step 2: of two movers that end up inside each other, one yields: the one whose own
    # move took it nearer to where the other stood (closer[i, j]); on a tie the faster,
    # then the higher index.
    sp = jnp.asarray(speeds, jnp.float32)
    idx = np.arange(n)
    tie_yields = (sp[:, None] > sp[None]) | ((sp[:, None] == sp[None]) & (idx[:, None] > idx[None]))
    revert = []
    for j in range(n):
        between = _dist(mx, my, mx[j], my[j])
        clash = (between < contact) & (between < before[j] - _CLOSER_TOL) & other[j]
        # |m_i - o_j| is after[i, j] for a kept move and before[i, j] for a cancelled one.
        closer = before[j] - jnp.where(keep, after[j], before[j])
        # closer[j, i]; before is symmetric.
        closer_t = before[j] - _dist(mx[j], my[j], ox, oy)
        tie = tie_yields[:, j].reshape((n,) + (1,) * nb)
        yields = (closer > closer_t + _CLOSER_TOL) | (
            (jnp.abs(closer - closer_t) <= _CLOSER_TOL) & tie
        )
        revert.append(clash & yields)
    revert = once(_any(revert))
    fx, fy = jnp.where(revert, ox, mx), jnp.where(revert, oy, my)
    return jnp.stack([fx, fy], axis=1)


def _dist(ax, ay, bx, by):
    """|a - b| elementwise, as `_pairwise` computes each entry (bit-identical)."""
    dx = ax - bx
    dy = ay - by
    return jnp.sqrt(dx * dx + dy * dy)


def _any(parts):
    """Elementwise OR of an iterable of bool arrays."""
    out = None
    for p in parts:
        out = p if out is None else out | p
    return out


def blocked_moves(
    agent_pos: jax.Array,
    speeds: jax.Array,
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
    xs, ys = x[:n], y[:n]
    sp = jnp.asarray(speeds, jnp.float32).reshape((n,) + (1,) * nb)
    contact = contact_distance(config)
    bodies = has_bodies(config)
    if bodies:
        # (N, *B) per other agent j, shared by every move. Self pairs are computed and
        # masked out: rows of one (N, *B) op cost less than slicing them apart.
        before = [_dist(xs, ys, x[j], y[j]) - _CLOSER_TOL for j in range(a)]
        other = [jnp.asarray(np.arange(n) != j).reshape((n,) + (1,) * nb) for j in range(a)]
    cols = []
    # One (N, *B) array per action rather than an (N, 5, A, *B) broadcast: XLA fuses each
    # into one pass, and consumers slicing blocked[:, k] see through the final stack.
    for k in range(N_ACTIONS):
        if ACTION_DX[k] == 0 and ACTION_DY[k] == 0:
            # Stay ends where the agent stands: never stuck, never closer to anyone.
            cols.append(jnp.zeros(xs.shape, bool))
            continue
        nx = jnp.clip(xs + ACTION_DX[k] * sp, 0.0, config.canvas)  # (N, *B)
        ny = jnp.clip(ys + ACTION_DY[k] * sp, 0.0, config.canvas)
        out = (nx == xs) & (ny == ys)
        if bodies:
            for j in range(a):
                after = _dist(nx, ny, x[j], y[j])
                hit = (after < contact) & (after < before[j]) & other[j]
                if only is not None:
                    hit = hit & only[:, j]
                out = out | hit
        cols.append(out)
    return jnp.stack(cols, axis=1)
