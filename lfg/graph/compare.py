"""Greedy vs exact pruning: how often and by how much greedy loses likelihood."""

from __future__ import annotations

from typing import Any

import numpy as np

from lfg.graph.exact import log_likelihood_unchecked, prune_exact_unchecked
from lfg.graph.greedy import prune_greedy_numpy
from lfg.graph.validate import validate_weights

__all__ = ["compare_greedy_exact"]


def compare_greedy_exact(w_batch: Any, tol: float = 1e-9) -> dict[str, float | int]:
    """Run both prunings on every matrix and summarise the likelihood gap.

    Greedy here is the NumPy reference (identical to the JAX one), in float64.

    Args:
        w_batch: (..., A, A + M) weights.
        tol: log-likelihood difference below which the two count as equally likely.

    Returns:
        dict with n_graphs; frac_assignment_differs (leader arrays differ);
        frac_greedy_worse (exact log-likelihood > greedy + tol); mean_log_gap and
        max_log_gap (exact minus greedy log-likelihood, >= 0, over graphs where both are
        finite); mean_likelihood_ratio (mean greedy/exact likelihood, same graphs);
        n_greedy_zero (graphs where greedy has likelihood 0 but exact does not).
    """
    w = validate_weights(w_batch).astype(np.float64)
    w = w.reshape((-1,) + w.shape[-2:])
    greedy = prune_greedy_numpy(w)
    exact = prune_exact_unchecked(w)
    ll_g = log_likelihood_unchecked(w, greedy)
    ll_e = log_likelihood_unchecked(w, exact)
    finite = np.isfinite(ll_g) & np.isfinite(ll_e)
    gap = np.where(finite, ll_e - ll_g, 0.0)
    n = len(w)
    with np.errstate(invalid="ignore"):
        worse = (ll_e > ll_g + tol) | (np.isfinite(ll_e) & ~np.isfinite(ll_g))
    return {
        "n_graphs": int(n),
        "frac_assignment_differs": float((greedy != exact).any(axis=-1).mean()) if n else 0.0,
        "frac_greedy_worse": float(worse.mean()) if n else 0.0,
        "mean_log_gap": float(gap[finite].mean()) if finite.any() else 0.0,
        "max_log_gap": float(gap[finite].max()) if finite.any() else 0.0,
        "mean_likelihood_ratio": float(np.exp(-gap[finite]).mean()) if finite.any() else 1.0,
        "n_greedy_zero": int((np.isfinite(ll_e) & ~np.isfinite(ll_g)).sum()),
    }
