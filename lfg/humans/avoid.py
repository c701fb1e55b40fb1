"""How a simulated human walks round another agent's body (the game's body rule).

The game cancels a move into another agent's body (`lfg.game.bodies`); a simulated human
does not make such a move in the first place but sidesteps, a move at right angles to the
blocked one:

- to the side its force favours or, when the obstacle is nearly head-on (the force's
  sideways part is at most `head_on` times its forward part), to its right, as people
  passing each other keep right (two walkers blocking each other head-on then part instead
  of sidestepping the same way forever);
- while the move it wants stays blocked, it keeps sidestepping the way it went last step,
  and it does not undo a sidestep with the opposite move the step after (so it walks
  round the obstacle instead of stepping back and forth in front of it);
- if that sidestep is blocked too, the other one; if both are, it stays;
- a human whose way is blocked by the very agent it walks to (its leader) stays: it has
  caught up, and a follower does not walk round its leader (nor, meeting its leader
  head-on, dance from side to side in front of it: it lets the leader pass).

`side` is the per-human memory of the last sidestep (0: none).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from lfg.game.actions import DOWN, LEFT, N_ACTIONS, RIGHT, STAY, UP
from lfg.game.fuse import once

HEAD_ON = 0.25


def _is_blocked(blocked, a: jax.Array) -> jax.Array:
    """(N, *B) bool: action a (N, *B) is among the blocked moves (N, 5, *B), or a sequence
    of five (N, *B) arrays, one per action."""
    out = jnp.zeros_like(a, bool)
    for k in range(N_ACTIONS):
        out = out | ((a == k) & blocked[k])
    return out


def avoid_bodies(
    a: jax.Array,
    f: jax.Array,
    blocked: jax.Array,
    side: jax.Array,
    by_leader: jax.Array | None = None,
    head_on: float = HEAD_ON,
) -> tuple[jax.Array, jax.Array]:
    """(action, side): the move to make instead of a blocked move `a`, and the new memory.

    a: (N, *B) the move the human wants; f: (N, 2, *B) its force; blocked: (N, 5, *B) the
    moves bodies rule out (`lfg.game.bodies.blocked_moves`); side: (N, *B) last sidestep;
    by_leader: optional (N, 5, *B) the moves blocked by the agent each human walks to.
    """
    fx, fy = f[:, 0], f[:, 1]
    # Undoing last step's sidestep counts as blocked.
    back = jnp.where(
        side == UP, DOWN, jnp.where(side == DOWN, UP, jnp.where(side == LEFT, RIGHT, LEFT))
    )
    # Per action, (N, *B) each: no (N, 5, *B) array for XLA to build and slice again.
    blocked = [blocked[:, k] | ((side != STAY) & (back == k)) for k in range(N_ACTIONS)]
    if by_leader is not None:
        by_leader = [by_leader[:, k] for k in range(N_ACTIONS)]
    vertical = (a == UP) | (a == DOWN)
    f_side = jnp.where(vertical, fx, fy)
    f_along = jnp.abs(jnp.where(vertical, fy, fx))
    plus = jnp.where(vertical, RIGHT, UP)  # the sidestep along +x or +y
    minus = jnp.where(vertical, LEFT, DOWN)
    favoured = jnp.where(f_side >= 0, plus, minus)
    right_hand = jnp.where(
        a == UP, RIGHT, jnp.where(a == DOWN, LEFT, jnp.where(a == LEFT, UP, DOWN))
    )
    first = jnp.where(jnp.abs(f_side) <= head_on * f_along, right_hand, favoured)
    # Keep going round the way it went last step.
    first = jnp.where((side == plus) | (side == minus), side, first)
    second = jnp.where(first == plus, minus, plus)
    step_aside = jnp.where(
        ~_is_blocked(blocked, first),
        first,
        jnp.where(~_is_blocked(blocked, second), second, STAY),
    )
    stuck = _is_blocked(blocked, a)
    if by_leader is not None:
        step_aside = jnp.where(_is_blocked(by_leader, a), STAY, step_aside)
    action = jnp.where(stuck, step_aside, a).astype(jnp.int32)
    memory = jnp.where(stuck, step_aside, STAY).astype(jnp.int32)
    # One array out, not two: XLA:CPU would recompute the whole chain (forces, blocked
    # moves) once for each output, which made a simulated step about 3x slower.
    both = once(action * N_ACTIONS + memory, N_ACTIONS * N_ACTIONS)
    return both // N_ACTIONS, both % N_ACTIONS
