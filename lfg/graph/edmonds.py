"""Chu-Liu/Edmonds maximum-weight spanning arborescence (NumPy, recursive contraction)."""

from __future__ import annotations

import numpy as np

__all__ = ["max_arborescence"]


def _find_cycle(parent: np.ndarray, root: int) -> np.ndarray | None:
    """Nodes of one cycle of the parent map, or None when every chain reaches `root`."""
    n = len(parent)
    state = np.zeros(n, dtype=np.int8)  # 0 unseen, 1 on the current walk, 2 known acyclic
    state[root] = 2
    for start in range(n):
        walk = []
        v = start
        while state[v] == 0:
            state[v] = 1
            walk.append(v)
            v = parent[v]
        if state[v] == 1:  # came back to the current walk: the tail from v is a cycle
            return np.asarray(walk[walk.index(v) :])
        state[walk] = 2
    return None


def max_arborescence(score: np.ndarray, root: int) -> np.ndarray:
    """Maximum total-score spanning arborescence rooted at `root`.

    Args:
        score: (n, n) float; score[c, p] is the value of node c taking parent p, -inf for
            a missing edge. The diagonal and row `root` are ignored.
        root: index of the root node.

    Returns:
        (n,) int parent of each node, -1 for the root.

    Raises:
        ValueError: some node has no finite parent edge in a contraction (no arborescence).
    """
    n = score.shape[0]
    s = np.array(score, dtype=np.float64)
    s[np.arange(n), np.arange(n)] = -np.inf
    s[root, :] = -np.inf
    best = np.argmax(s, axis=1)
    best[root] = -1
    best_score = s[np.arange(n), best]
    if not np.isfinite(np.delete(best_score, root)).all():
        raise ValueError("a node has no finite parent edge: no spanning arborescence")
    cycle = _find_cycle(best, root)
    if cycle is None:
        return best

    in_cycle = np.zeros(n, dtype=bool)
    in_cycle[cycle] = True
    rest = np.flatnonzero(~in_cycle)  # always holds the root: it never has a parent
    m = len(rest)
    x = m  # index of the contracted cycle in the smaller problem
    s2 = np.full((m + 1, m + 1), -np.inf)
    s2[:m, :m] = s[np.ix_(rest, rest)]
    into = s[np.ix_(rest, cycle)]  # a node outside taking a parent inside the cycle
    enter_parent = cycle[np.argmax(into, axis=1)]
    s2[:m, x] = into.max(axis=1)
    # The cycle as a child: replacing v's cycle edge by (v <- p) changes the total by
    # s[v, p] - s[v, best[v]]; best scores are finite, so -inf stays -inf (no NaN).
    gain = s[np.ix_(cycle, rest)] - best_score[cycle][:, None]
    exit_child = cycle[np.argmax(gain, axis=0)]
    s2[x, :m] = gain.max(axis=0)

    sub = max_arborescence(s2, int(np.flatnonzero(rest == root)[0]))
    parent = np.full(n, -1)
    parent[cycle] = best[cycle]
    for k, node in enumerate(rest):
        if node != root:
            parent[node] = enter_parent[k] if sub[k] == x else rest[sub[k]]
    parent[exit_child[sub[x]]] = rest[sub[x]]
    return parent
