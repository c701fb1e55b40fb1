"""The game state: an immutable pytree.

Layout: entity axes lead, batch axes trail. One game has `agent_pos` of shape (A, 2);
a batch of B games laid out for speed has (A, 2, B). Every function in `lfg.game` is
polymorphic in the trailing batch axes, so it runs on one game, on a batch-last batch
(fastest on CPU: the probe in shared/notes/probes.md found 20x), and under `jax.vmap`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp


class GameState(eqx.Module):
    """State of a game (or of a batch of games, batch axes last).

    Attributes (A agents, M goals, *B batch axes):
        agent_pos: (A, 2, *B) float32 positions.
        agent_vel: (A, 2, *B) float32 displacement of the last step.
        goal_pos: (M, 2, *B) float32 stationary goal positions.
        goal_alive: (M, *B) bool, False once captured.
        captured_at: (M, *B) int32, step at which the goal was captured, or -1.
        first_captured: (*B) int32, index of the first captured goal, or -1.
        t: (*B) int32, steps taken.
        done: (*B) bool, the episode has ended; `step` leaves a done game unchanged.
    """

    agent_pos: jax.Array
    agent_vel: jax.Array
    goal_pos: jax.Array
    goal_alive: jax.Array
    captured_at: jax.Array
    first_captured: jax.Array
    t: jax.Array
    done: jax.Array

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return tuple(self.t.shape)

    def live_step(self) -> jax.Array:
        """() int32 the step of the batch's live games (-1 when none is live).

        In `play` every live game is at the same step; in `lfg.game.lanes` they agree
        modulo the refill period. A finished game's frozen step is left out either way.
        """
        return jnp.where(self.done, -1, self.t).max()

    def entity_pos(self) -> jax.Array:
        """(A + M, 2, *B): agents then goals (the leader-column order)."""
        return jnp.concatenate([self.agent_pos, self.goal_pos], axis=0)


def batch_last(tree):
    """Move a leading batch axis (as `vmap` makes) to the end of every leaf."""
    return jax.tree.map(lambda a: jnp.moveaxis(a, 0, -1), tree)


def batch_first(tree):
    """Move a trailing batch axis to the front of every leaf (inverse of `batch_last`)."""
    return jax.tree.map(lambda a: jnp.moveaxis(a, -1, 0), tree)


def index_game(tree, b: int):
    """Game `b` of a batch-last state."""
    return jax.tree.map(lambda a: a[..., b], tree)
