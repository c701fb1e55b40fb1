"""Leader-follower graphs over the agents that are present.

In real scenes an agent slot is often empty: the person has not arrived yet or has
already left (`Dataset.agent_present` is False). Such an agent cannot lead anyone, so it
is a leaf of the graph. Dropping it from the graph therefore leaves the present agents'
maximum-likelihood graph G* unchanged under both greedy and exact pruning, and it keeps
big scenes cheap (73 agent slots, at most 26 present at once in ETH/UCY).

Shapes: N graphs, A agent slots, M >= 0 goals. A weight matrix `w` has shape
(N, A, A + M) (columns: the A agents, then the M goals), `present` (N, A) and
`alive` (N, M).

- `candidates`: who may lead whom (other present agents, live goals).
- `restrict_to_candidates`: scores restricted to the candidates, rows renormalised.
- `compact_present`: the graphs re-indexed over their present agents only.
- `prune_present`: prune those compact graphs; leaders and ultimate goals back in the
  full layout, -1 for absent agents.

`lfg.experiments.evaluate` uses these to evaluate any scorer's graphs.
"""

from __future__ import annotations

import numpy as np

from lfg.errors import LfgError
from lfg.graph.exact import prune_exact_unchecked
from lfg.graph.greedy import prune_greedy_jit
from lfg.graph.inference import ultimate_goal
from lfg.graph.prune import PRUNE_METHODS

__all__ = ["candidates", "compact_present", "prune_present", "restrict_to_candidates"]

# Greedy runs in blocks of this many graphs (faster than one huge batch); a smaller last
# block is padded to a power of two, so jit compiles few shapes.
_GREEDY_BLOCK = 32768


def _check_method(method: str) -> None:
    if method not in PRUNE_METHODS:
        raise LfgError("method", f"unknown method {method!r}; allowed: 'greedy', 'exact'")


def candidates(present: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """(N, A, A + M) bool: column k is a candidate leader of follower i.

    Args:
        present: (N, A) bool, the agents present in each graph.
        alive: (N, M) bool, the goals not yet captured.

    Returns:
        Agent columns: the other present agents (never i itself). Goal columns: the live
        goals. The rows of absent followers are filled in the same way.
    """
    present = np.asarray(present, bool)
    alive = np.asarray(alive, bool)
    a = present.shape[-1]
    return np.concatenate(
        [present[:, None, :] & ~np.eye(a, dtype=bool), np.repeat(alive[:, None, :], a, axis=1)],
        axis=-1,
    )


def restrict_to_candidates(
    w: np.ndarray, present: np.ndarray, alive: np.ndarray, overwrite: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Scores restricted to the candidates of each follower, rows renormalised.

    A follower whose scores put no mass on its candidates gets the uniform row over
    them; a follower with no candidate at all (alone, every goal captured), the uniform
    row over the goals. With no goals (M = 0) both keep the all-zero row instead: a
    scorer that gives an agent no leader says it leads itself (an initiator). Every other
    row of the result sums to 1.

    Args:
        w: (N, A, A + M) scores, finite and >= 0.
        present: (N, A) bool.
        alive: (N, M) bool.
        overwrite: allow the result to be written into `w` (when it is float32) to save
            a copy.

    Returns:
        (ws, mask): ws (N, A, A + M) float32, the restricted scores; mask (N, A, A + M)
        bool, `candidates(present, alive)`.
    """
    mask = candidates(present, alive)
    a = mask.shape[1]
    m = mask.shape[-1] - a
    ws = np.asarray(w, np.float32) if overwrite else np.array(w, np.float32)
    ws *= mask
    s = ws.sum(axis=-1)
    bad = ~(s > 0)
    ws /= np.where(bad, 1.0, s)[..., None]
    if bad.any() and m > 0:
        n_cand = mask[bad].sum(axis=-1, keepdims=True)
        goals = np.concatenate([np.zeros(a), np.full(m, 1.0 / max(m, 1))]).astype(np.float32)
        ws[bad] = np.where(n_cand > 0, mask[bad] / np.maximum(n_cand, 1), goals)
    return ws, mask


def _bucket(n: int) -> int:
    return min(_GREEDY_BLOCK, max(1024, 1 << (n - 1).bit_length()))


def compact_present(
    w: np.ndarray, present: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The graphs re-indexed over their present agents.

    Args:
        w: (N, A, A + M) weights whose present rows give 0 to absent agents.
        present: (N, A) bool.

    Returns:
        (wc, sel, sub). K is the largest number of present agents in a graph, rounded up
        to a multiple of 8 and at most A (fewer shapes for jit to compile).
        wc (N, K, K + M): the weights among the present agents (compact agent k is
        original agent sel[n, k]), then the goals.
        sel (N, K) int: original index of compact agent k (present agents first, in
        order).
        sub (N, K) bool: compact agent k is a present agent. The rows of padding agents
        (sub False) are one-hot on the first goal (all zero when M = 0: initiators), so
        they are leaves that neither pruning method can disagree on.
    """
    n, a = present.shape
    m = w.shape[-1] - a
    k = min(a, -(-max(1, int(present.sum(axis=-1).max(initial=0))) // 8) * 8)
    sel = np.argsort(~present, axis=-1, kind="stable")[:, :k]
    sub = np.take_along_axis(present, sel, axis=-1)
    rows = np.take_along_axis(w, sel[:, :, None], axis=1)  # (N, K, A + M)
    agents = np.take_along_axis(rows[:, :, :a], sel[:, None, :], axis=2) * sub[:, None, :]
    wc = np.concatenate([agents, rows[:, :, a:]], axis=-1)
    pad = np.zeros(k + m, wc.dtype)
    if m:
        pad[k] = 1.0
    wc[~sub] = pad
    return wc, sel, sub


def _prune_blocks(wc: np.ndarray, method: str) -> np.ndarray:
    """(N, K, K + M) valid weights -> (N, K) int32 leaders."""
    if method == "exact":
        return prune_exact_unchecked(wc.astype(np.float64))
    out = np.zeros(wc.shape[:2], np.int32)
    for lo in range(0, len(wc), _GREEDY_BLOCK):
        blk = wc[lo : lo + _GREEDY_BLOCK]
        n = len(blk)
        padded = np.empty((_bucket(n),) + wc.shape[1:], np.float32)
        padded[:n] = blk
        padded[n:] = blk[0]
        out[lo : lo + n] = np.asarray(prune_greedy_jit(padded))[:n]
    return out


def prune_present(
    w: np.ndarray, present: np.ndarray, method: str = "greedy", goals: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """Prune graphs restricted to their present agents.

    Args:
        w: (N, A, A + M) weights, rows summing to 1; rows of present agents give 0 to
            absent agents (`restrict_to_candidates` makes such rows).
        present: (N, A) bool.
        method: "greedy" (paper) or "exact" (maximum likelihood).
        goals: also return the ultimate goals (else None).

    Returns:
        (leader, goal): leader (N, A) int32 leader columns in the full layout
        ([0, A) agents, [A, A + M) goals); goal (N, A) int32 ultimate goal index in
        [0, M) (`lfg.graph.ultimate_goal`). Both are -1 for absent agents (and the
        leader of an initiator, M = 0). The leaders of
        the present agents form an acyclic graph and are present agents or goals, except
        in a graph of probability 0 (every goal captured, present agents who can only
        follow each other), where breaking the forced cycle may pick an absent agent.

    Raises:
        LfgError: unknown method.
    """
    _check_method(method)
    w = np.asarray(w, np.float32)
    present = np.asarray(present, bool)
    n, a = present.shape
    leader = np.full((n, a), -1, np.int32)
    goal = np.full((n, a), -1, np.int32)
    if n == 0 or not present.any():
        return leader, (goal if goals else None)
    if present.all():  # nothing to drop (simulated games): prune as is
        leader = _prune_blocks(w, method)
        return leader, (ultimate_goal(leader, a) if goals else None)
    wc, sel, sub = compact_present(w, present)
    k = sel.shape[1]
    lc = _prune_blocks(wc, method)
    full = np.where(lc < k, np.take_along_axis(sel, np.clip(lc, 0, k - 1), axis=-1), lc - k + a)
    full = np.where(lc < 0, -1, full)  # initiators (M = 0) stay -1
    rows = np.broadcast_to(np.arange(n)[:, None], sel.shape)
    leader[rows[sub], sel[sub]] = full[sub]
    if not goals:
        return leader, None
    goal[rows[sub], sel[sub]] = ultimate_goal(lc, k)[sub]
    return leader, goal
