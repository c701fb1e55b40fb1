"""The potential-field planner of the paper's Eq. 1 and Appendix VII.

U(q) = sum_k theta_k U_att(rho_k(q))  +  sum_j theta_j U_rep(gamma_j(q))

U_att is the Appendix's 1/2 eps rho^2 within `quad_radius` d* of the attraction and, beyond
it, the textbook conic continuation eps d* rho - 1/2 eps d*^2 (same value and slope at d*).
Far from its attractions an agent so feels each one with weight theta alone, which is what
the paper's Sec. V trade-off "theta_g = 0.6 vs theta_c = 0.4" needs to mean anything: with a
pure quadratic the agent would stop at the weighted average of the attractions, between
its goal and the crowd, and never reach the goal. `quad_radius=None` gives the pure
quadratic. See docs/game.md.

U_rep is zero outside the range gamma0. Inside, the paper prints the field
1/2 eta (1/gamma - 1/gamma0) but the gradient eta (1/gamma - 1/gamma0) / gamma^2 grad gamma,
which is the gradient of Khatib's squared form 1/2 eta (1/gamma - 1/gamma0)^2. Both are
available (`FieldConfig.repulsion`): "squared" (default: the paper's gradient, smooth at
gamma0) and "linear" (the paper's printed field). See docs/game.md.

All functions are polymorphic in trailing batch axes (see `lfg.game.state`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.actions import DOWN, LEFT, RIGHT, STAY, UP
from lfg.game.params import settings_pytree

REPULSIONS = ("squared", "linear")
_TINY = 1e-6


@settings_pytree
@dataclass(frozen=True)
class FieldConfig:
    """Potential-field constants (the paper gives their roles, not their values).

    Attributes:
        epsilon: attraction gain eps (same for all attractions). Only ratios matter for
            the chosen action, so eps = 1 fixes the unit.
        quad_radius: d*, where the attraction turns from quadratic to conic (None: never).
        eta: repulsion gain. With eps = 1 and gamma0 = 30, eta = 2500 puts the balance of
            a unit attraction at 10 units and one repeller at about 7 units, so agents keep
            apart yet still fit inside a capture radius of 20 (docs/game.md).
        gamma0: repulsion range.
        repulsion: "squared" (Khatib; the paper's printed gradient) or "linear" (the
            paper's printed field).
        flat_tol: below this force magnitude the field counts as flat and the agent stays.
    """

    epsilon: float = 1.0
    quad_radius: float | None = 20.0
    eta: float = 2500.0
    gamma0: float = 30.0
    repulsion: Literal["squared", "linear"] = "squared"
    flat_tol: float = 1e-3

    def __post_init__(self) -> None:
        if self.repulsion not in REPULSIONS:
            raise LfgError("repulsion", f"must be one of {REPULSIONS}, got {self.repulsion!r}")
        for name in ("epsilon", "eta", "gamma0"):
            if not getattr(self, name) >= 0:
                raise LfgError(name, f"must be >= 0, got {getattr(self, name)!r}")


def _repulsion_potential(gamma: jax.Array, f: FieldConfig) -> jax.Array:
    inv = 1.0 / jnp.maximum(gamma, _TINY) - 1.0 / f.gamma0
    u = 0.5 * f.eta * (inv**2 if f.repulsion == "squared" else inv)
    return jnp.where(gamma < f.gamma0, u, 0.0)


def _repulsion_magnitude(gamma: jax.Array, f: FieldConfig) -> jax.Array:
    """-dU_rep/dgamma (>= 0 inside the range: pushes away)."""
    g = jnp.maximum(gamma, _TINY)
    if f.repulsion == "squared":
        m = f.eta * (1.0 / g - 1.0 / f.gamma0) / g**2
    else:
        m = 0.5 * f.eta / g**2
    return jnp.where(gamma < f.gamma0, m, 0.0)


def potential(
    q: jax.Array,
    attract: jax.Array,
    attract_w: jax.Array,
    repel: jax.Array,
    repel_w: jax.Array,
    field: FieldConfig,
) -> jax.Array:
    """U(q) of Eq. 1 for each of N agents.

    Args:
        q: (N, 2, *B) agent positions.
        attract: (N, K, 2, *B) attraction points; attract_w: (N, K, *B) weights theta.
        repel: (J, 2, *B) obstacles; repel_w: (N, J, *B) weights (0 = not an obstacle).
    Returns (N, *B).
    """
    d = attract - q[:, None]
    rho2 = d[:, :, 0] ** 2 + d[:, :, 1] ** 2
    u = 0.5 * field.epsilon * rho2
    if field.quad_radius is not None:
        ds = field.quad_radius
        rho = jnp.sqrt(rho2)
        u = jnp.where(rho <= ds, u, field.epsilon * (ds * rho - 0.5 * ds**2))
    u_att = (attract_w * u).sum(axis=1)
    r = q[:, None] - repel[None]
    gamma = jnp.sqrt(r[:, :, 0] ** 2 + r[:, :, 1] ** 2)
    u_rep = (repel_w * _repulsion_potential(gamma, field)).sum(axis=1)
    return u_att + u_rep


def force(
    q: jax.Array,
    attract: jax.Array,
    attract_w: jax.Array,
    repel: jax.Array,
    repel_w: jax.Array,
    field: FieldConfig,
) -> jax.Array:
    """-grad U(q) in closed form (same arguments as `potential`). Returns (N, 2, *B).

    The loops over attractions and obstacles are unrolled on purpose: each term is then an
    elementwise op on (N, *B) arrays (all agents at once), which XLA fuses into one pass
    over a batch-last batch (about 20x faster on CPU than the broadcast-and-reduce form).
    The x and y parts stay apart until the final stack, which consumers slicing f[:, 0]
    and f[:, 1] see through; a per-agent stack of (2, *B) pairs makes XLA:CPU emit one
    branchy, unvectorised loop over all of them. Terms are summed in the per-agent order.
    """
    k, j = attract.shape[1], repel.shape[0]
    qx, qy = q[:, 0], q[:, 1]
    fx = jnp.zeros_like(qx)
    fy = jnp.zeros_like(qy)
    for a in range(k):
        dx = attract[:, a, 0] - qx
        dy = attract[:, a, 1] - qy
        gain = attract_w[:, a] * field.epsilon
        if field.quad_radius is not None:
            rho = jnp.sqrt(dx * dx + dy * dy)
            gain = gain * jnp.minimum(1.0, field.quad_radius / jnp.maximum(rho, _TINY))
        fx = fx + gain * dx
        fy = fy + gain * dy
    for o in range(j):
        rx = qx - repel[o, 0]
        ry = qy - repel[o, 1]
        gamma = jnp.sqrt(rx * rx + ry * ry)
        # An obstacle exactly on top of the agent gives no direction: it adds nothing.
        inv = jnp.where(gamma > _TINY, 1.0 / jnp.maximum(gamma, _TINY), 0.0)
        mag = repel_w[:, o] * _repulsion_magnitude(gamma, field) * inv
        fx = fx + mag * rx
        fy = fy + mag * ry
    return jnp.stack([fx, fy], axis=1)


def action_scores(f: jax.Array) -> jax.Array:
    """(N, 5, *B): displacement of each action (stay, up, down, left, right) dotted with f."""
    fx, fy = f[:, 0], f[:, 1]
    return jnp.stack([jnp.zeros_like(fx), fy, -fy, -fx, fx], axis=1)


def greedy_action(f: jax.Array, field: FieldConfig) -> jax.Array:
    """(N, *B) int32: the action whose displacement best follows f; stay if f is flat.

    Equal to argmax of `action_scores` (first maximum wins, so stay beats a tie), written
    as comparisons so that it fuses with the force computation.
    """
    fx, fy = f[:, 0], f[:, 1]
    ax, ay = jnp.abs(fx), jnp.abs(fy)
    # Up/down win ties against left/right because they come first in the action order.
    vertical = ay >= ax
    a = jnp.where(vertical, jnp.where(fy > 0, UP, DOWN), jnp.where(fx < 0, LEFT, RIGHT))
    flat = (jnp.maximum(ax, ay) <= 0.0) | (jnp.sqrt(fx * fx + fy * fy) <= field.flat_tol)
    return jnp.where(flat, STAY, a).astype(jnp.int32)
