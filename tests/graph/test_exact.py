"""Exact pruning: Edmonds vs networkx and brute force, never worse than greedy."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from lfg.graph import (
    compare_greedy_exact,
    log_likelihood,
    prune,
    prune_exact,
    prune_greedy_numpy,
    random_weights_numpy,
    validate_leader,
)
from lfg.graph.brute import brute_force_best
from lfg.graph.edmonds import max_arborescence

ZERO_LOG = -1e4  # stand-in for log 0 in the networkx reference (log w >= -60 here)


def _nx_best(w: np.ndarray) -> float:
    """Best total log-weight by networkx (zero weights as ZERO_LOG), in our leader terms."""
    n_agents, n_cols = w.shape
    g = nx.DiGraph()
    g.add_node("root")
    for k in range(n_agents, n_cols):
        g.add_edge("root", k, weight=0.0)  # a goal's only parent is the virtual root
    for i in range(n_agents):
        for k in range(n_cols):
            if k != i:
                lw = np.log(w[i, k]) if w[i, k] > 0 else ZERO_LOG
                g.add_edge(k, i, weight=lw)  # arborescence edge: leader -> follower
    tree = nx.maximum_spanning_arborescence(g, attr="weight", preserve_attrs=True)
    return float(sum(d["weight"] for _, _, d in tree.edges(data=True)))


def _surrogate_ll(w: np.ndarray, leader: np.ndarray) -> float:
    chosen = w[np.arange(len(leader)), leader]
    return float(np.where(chosen > 0, np.log(np.where(chosen > 0, chosen, 1)), ZERO_LOG).sum())


def test_exact_matches_networkx_on_random_graphs() -> None:
    rng = np.random.default_rng(2024)
    n_checked = 0
    for n_agents in range(1, 7):
        for n_goals in range(1, 5):
            for zeros in (0.0, 0.3, 0.6):
                ws = random_weights_numpy(rng, n_agents, n_goals, (5,), zero_frac=zeros)
                ws = np.maximum(ws, 1e-25 * (ws > 0))  # no positive weight below e^-60
                leaders = prune_exact(ws)
                for w, leader in zip(ws, leaders, strict=True):
                    validate_leader(leader, n_agents, n_goals)
                    assert _surrogate_ll(w, leader) == pytest.approx(_nx_best(w), abs=1e-7)
                    n_checked += 1
    assert n_checked >= 300


def test_exact_matches_brute_force_and_beats_greedy() -> None:
    rng = np.random.default_rng(7)
    for n_agents, n_goals in [(1, 2), (2, 1), (3, 2), (4, 1), (4, 3)]:
        for zeros in (0.0, 0.5):
            for w in random_weights_numpy(
                rng, n_agents, n_goals, (8,), zero_frac=zeros, levels=4 * (zeros > 0)
            ):
                _, best = brute_force_best(w)
                ll_exact = float(log_likelihood(w, prune(w, "exact")))
                ll_greedy = float(log_likelihood(w, prune_greedy_numpy(w)))
                if np.isfinite(best):
                    assert ll_exact == pytest.approx(best, abs=1e-9)
                else:
                    assert ll_exact == -np.inf
                assert ll_exact >= ll_greedy - 1e-9


def test_exact_on_cycle_graph_still_returns_acyclic() -> None:
    w = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # every acyclic assignment has p = 0
    leader = prune(w, "exact")
    validate_leader(leader, 2, 1)
    assert log_likelihood(w, leader) == -np.inf
    # Only one zero-weight edge is needed: one agent keeps its (certain) leader.
    assert (w[[0, 1], leader] == 1.0).sum() == 1


def test_greedy_can_lose_and_compare_reports_it() -> None:
    # Agent 0 is surer (0.5 > 0.45) and takes agent 1, leaving agent 1 a 0.2 goal:
    # 0.5 * 0.2 = 0.1. Exact lets 1 follow 0 and 0 take goal 0: 0.45 * 0.5 = 0.225.
    w = np.array([[0.0, 0.5, 0.5, 0.0, 0.0], [0.45, 0.0, 0.2, 0.2, 0.15]])
    np.testing.assert_array_equal(prune(w), [1, 2])
    np.testing.assert_array_equal(prune(w, "exact"), [2, 0])
    stats = compare_greedy_exact(np.stack([w, w]))
    assert stats == pytest.approx(
        {
            "n_graphs": 2,
            "frac_assignment_differs": 1.0,
            "frac_greedy_worse": 1.0,
            "mean_log_gap": np.log(2.25),
            "max_log_gap": np.log(2.25),
            "mean_likelihood_ratio": 1 / 2.25,
            "n_greedy_zero": 0,
        }
    )
    rng = np.random.default_rng(3)
    stats = compare_greedy_exact(random_weights_numpy(rng, 6, 4, (200,)))
    assert 0 < stats["frac_greedy_worse"] <= stats["frac_assignment_differs"] <= 1
    assert 0 < stats["mean_log_gap"] <= stats["max_log_gap"]
    assert 0 < stats["mean_likelihood_ratio"] < 1


def test_max_arborescence_rejects_unreachable_nodes() -> None:
    score = np.full((3, 3), -np.inf)
    score[1, 0] = 0.0  # node 2 has no parent edge
    with pytest.raises(ValueError, match="no spanning arborescence"):
        max_arborescence(score, 0)
