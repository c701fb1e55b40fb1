"""Moving the robot toward a point with the five discrete actions."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from lfg.game.actions import DOWN, LEFT, RIGHT, STAY, UP
from lfg.game.config import GameConfig
from lfg.game.state import GameState


def move_toward(pos: jax.Array, target: jax.Array, speed: float) -> jax.Array:
    """(*B) int32 action along the axis of the larger gap; stay once within half a step.

    pos, target: (2, *B).
    """
    dx = target[0] - pos[0]
    dy = target[1] - pos[1]
    close = jnp.maximum(jnp.abs(dx), jnp.abs(dy)) < 0.5 * speed
    return jnp.where(close, STAY, axis_action(dx, dy)).astype(jnp.int32)


def axis_action(dx: jax.Array, dy: jax.Array) -> jax.Array:
    """(*B) the move along the axis of the larger of the components dx, dy (*B); a tie
    moves vertically."""
    vertical = jnp.abs(dy) >= jnp.abs(dx)
    return jnp.where(vertical, jnp.where(dy > 0, UP, DOWN), jnp.where(dx < 0, LEFT, RIGHT))


def robot_pos(state: GameState, config: GameConfig) -> jax.Array:
    """(2, *B) the robot's position."""
    return state.agent_pos[config.robot_index]


def pick(points: jax.Array, index: jax.Array) -> jax.Array:
    """(2, *B) row `index` (*B) of points (K, 2, *B) (a select chain: fuses batch-last)."""
    out = points[0]
    for k in range(1, points.shape[0]):
        out = jnp.where(index == k, points[k], out)
    return out


def human_goal_distances(state: GameState, config: GameConfig) -> jax.Array:
    """(H, M, *B) distance of each human to each goal."""
    h = config.n_humans
    d = state.agent_pos[:h, None] - state.goal_pos[None]
    return jnp.sqrt(d[:, :, 0] ** 2 + d[:, :, 1] ** 2)


def pick_rows(x: jax.Array, index: jax.Array) -> jax.Array:
    """(G, 2) rows x[g, index[g]] of x (G, A, 2)."""
    return jnp.take_along_axis(x, index[:, None, None], axis=1)[:, 0]


def batch_first_positions(state: GameState) -> jax.Array:
    """(G, A, 2) agent positions of a batch-last state with one batch axis."""
    return jnp.moveaxis(state.agent_pos, -1, 0)


def closest_human(pos: jax.Array, config: GameConfig) -> jax.Array:
    """(G,) int32 the human nearest the robot; pos (G, A, 2)."""
    h, r = config.n_humans, config.robot_index
    d = jnp.linalg.norm(pos[:, :h] - pos[:, r : r + 1], axis=-1)
    return jnp.argmin(d, axis=-1).astype(jnp.int32)
