"""Random weight matrices for tests, benchmarks and the greedy-vs-exact comparison."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError

__all__ = ["random_weights", "random_weights_numpy"]


def random_weights(
    key: jax.Array,
    n_agents: int,
    n_goals: int,
    batch_shape: tuple[int, ...] = (),
    concentration: float = 1.0,
) -> jax.Array:
    """Rows drawn from a symmetric Dirichlet over each agent's A + M - 1 candidates.

    Args:
        key: JAX PRNG key.
        n_agents, n_goals: A >= 1, M >= 1.
        batch_shape: leading dimensions.
        concentration: Dirichlet alpha > 0 (small alpha: peaked, confident rows).

    Returns:
        (*batch_shape, A, A + M) float32 valid weights (w[i, i] = 0, rows sum to 1).
    """
    if n_agents < 1 or n_goals < 1:
        raise LfgError("n_agents/n_goals", f"need >= 1 each, got {n_agents}, {n_goals}")
    if not concentration > 0:
        raise LfgError("concentration", f"must be > 0, got {concentration}")
    shape = tuple(batch_shape) + (n_agents, n_agents + n_goals)
    g = jax.random.gamma(key, concentration, shape)
    # Normalised Gamma draws with the self column zeroed = Dirichlet over the others.
    self_col = jnp.arange(n_agents)[:, None] == jnp.arange(n_agents + n_goals)[None, :]
    g = jnp.where(self_col, 0.0, g)
    return g / g.sum(axis=-1, keepdims=True)


def random_weights_numpy(
    rng: np.random.Generator,
    n_agents: int,
    n_goals: int,
    batch_shape: tuple[int, ...] = (),
    zero_frac: float = 0.0,
    levels: int = 0,
    concentration: float = 0.7,
) -> np.ndarray:
    """NumPy float64 counterpart of `random_weights` with knobs for hard cases.

    Args:
        rng: seeded NumPy generator.
        n_agents, n_goals: A >= 1, M >= 1.
        batch_shape: leading dimensions.
        zero_frac: fraction of entries set to exactly 0 (a row left empty puts all its
            mass on goal 0).
        levels: if > 0, weights are rounded to a coarse grid first, so ties are common.
        concentration: Dirichlet alpha.

    Returns:
        (*batch_shape, A, A + M) float64 valid weights.
    """
    if n_agents < 1 or n_goals < 1:
        raise LfgError("n_agents/n_goals", f"need >= 1 each, got {n_agents}, {n_goals}")
    shape = tuple(batch_shape) + (n_agents, n_agents + n_goals)
    g = rng.gamma(concentration, size=shape)
    if levels:
        g = np.round(g * levels / 2)
    g[rng.random(shape) < zero_frac] = 0.0
    g[..., np.arange(n_agents), np.arange(n_agents)] = 0.0
    g[..., n_agents] += (g.sum(axis=-1) == 0) * 1.0
    return g / g.sum(axis=-1, keepdims=True)
