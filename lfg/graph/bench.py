"""Throughput of greedy pruning, exact pruning and edge marginals (`lfg bench graph`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

from lfg.errors import check_int
from lfg.graph.exact import prune_exact_unchecked
from lfg.graph.greedy import prune_greedy_jit
from lfg.graph.marginals import edge_marginals_jit
from lfg.graph.sample import random_weights_numpy

__all__ = ["bench_graph"]


def _median_seconds(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench_graph(
    batch: int = 100,
    n_agents: int = 6,
    n_goals: int = 4,
    repeats: int = 5,
    seed: int = 0,
) -> dict[str, Any]:
    """Graphs per second on `batch` random Dirichlet(1) matrices (median of `repeats`).

    Greedy and marginals run jitted over the whole batch (float32, compile time
    excluded by a warm-up call); exact runs the NumPy Edmonds loop over the batch.

    Raises:
        LfgError: batch or repeats < 1, n_agents or n_goals < 1.

    Returns:
        dict: batch, n_agents, n_goals, repeats, backend, device, and
        greedy_graphs_per_s, exact_graphs_per_s, marginals_graphs_per_s.
    """
    for name, value in (("batch", batch), ("repeats", repeats)):
        check_int(value, name)
    w_np = random_weights_numpy(
        np.random.default_rng(seed), n_agents, n_goals, (batch,), concentration=1.0
    )
    w = jax.numpy.asarray(w_np, dtype=jax.numpy.float32)
    greedy, marg = prune_greedy_jit, edge_marginals_jit
    jax.block_until_ready((greedy(w), marg(w)))  # compile outside the timed region
    t_greedy = _median_seconds(lambda: greedy(w), repeats)
    t_marg = _median_seconds(lambda: marg(w), repeats)
    t_exact = _median_seconds(lambda: prune_exact_unchecked(w_np), repeats)
    return {
        "batch": batch,
        "n_agents": n_agents,
        "n_goals": n_goals,
        "repeats": repeats,
        "backend": jax.default_backend(),
        "device": str(jax.devices()[0]),
        "greedy_graphs_per_s": batch / t_greedy,
        "exact_graphs_per_s": batch / t_exact,
        "marginals_graphs_per_s": batch / t_marg,
    }
