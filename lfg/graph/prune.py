"""`prune`: the one checked entry point for pruning to one leader per agent."""

from __future__ import annotations

from typing import Any

import numpy as np

from lfg.errors import LfgError
from lfg.graph.exact import prune_exact_unchecked
from lfg.graph.greedy import prune_greedy_jit
from lfg.graph.validate import validate_weights

__all__ = ["PRUNE_METHODS", "prune"]

PRUNE_METHODS = ("greedy", "exact")


def prune(w: Any, method: str = "greedy") -> np.ndarray:
    """One leader per agent, acyclic (paper Sec. III-B).

    Args:
        w: (..., A, A + M) leadership scores, rows summing to 1.
        method: "greedy" (paper's pruning, jitted JAX, float32) or "exact" (maximum
            likelihood via Chu-Liu/Edmonds, NumPy float64).

    Returns:
        (..., A) int32 NumPy array of leader columns in [0, A + M).

    Raises:
        LfgError: unknown method, or invalid w (see `validate_weights`).
    """
    if method not in PRUNE_METHODS:
        raise LfgError("method", f"unknown method {method!r}; allowed: 'greedy', 'exact'")
    w = validate_weights(w)
    if method == "exact":
        return prune_exact_unchecked(w)
    return np.asarray(prune_greedy_jit(w.astype(np.float32)))
