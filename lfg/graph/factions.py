"""Faction metrics against ground-truth leaders: root assignment and initiators.

Leader columns follow `Dataset.leader`: [0, A) agents, [A, A + M) goals, -1 unknown.

- An agent's *root* is the agent at the top of its chain of agent leaders, itself when
  its leader is a goal (`lfg.graph.inference.root_agent`).
- An *initiator* is an agent whose leader is a goal, i.e. whose root is itself. In data
  without goals (M = 0: animals, crowds, `lfg.data.movement`) a label naming the agent
  itself marks an initiator (it leads itself), and so does a pruned leader of -1.

These are mFLICA's evaluation (SDM 2018: faction-assignment accuracy and initiator
precision / recall / F-score), applied to any leader assignment. Counts are pooled over
examples (agent-timesteps); docs/evaluation.md says how this differs from mFLICA's
per-timestep averages.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfg.errors import LfgError
from lfg.graph.inference import root_agent, root_agent_unchecked

__all__ = [
    "FactionAccuracy",
    "faction_accuracy",
    "faction_counts",
    "initiators",
    "true_roots",
]

# faction_counts layout.
_N, _ROOT_N, _ROOT_HIT, _TP, _FP, _FN = range(6)


@dataclass(frozen=True)
class FactionAccuracy:
    """Root accuracy and initiator precision / recall / F-score (None without examples).

    `n_examples` counts the evaluated agent-timesteps, `n_root_examples` those whose true
    root is known (every agent on the chain labelled, the top one following a goal).
    """

    root_accuracy: float | None
    initiator_precision: float | None
    initiator_recall: float | None
    initiator_f_score: float | None
    n_examples: int
    n_root_examples: int
    true_positives: int
    false_positives: int
    false_negatives: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "root_accuracy": self.root_accuracy,
            "initiator_precision": self.initiator_precision,
            "initiator_recall": self.initiator_recall,
            "initiator_f_score": self.initiator_f_score,
            "n_examples": self.n_examples,
            "n_root_examples": self.n_root_examples,
            "true_positives": self.true_positives,
            "false_positives": self.false_positives,
            "false_negatives": self.false_negatives,
        }


def initiators(leader: Any, n_agents: int) -> np.ndarray:
    """(..., A) leader columns -> (..., A) bool: the leader is a goal or the agent itself."""
    leader = np.asarray(leader)
    return (leader >= n_agents) | (leader == np.arange(leader.shape[-1]))


def true_roots(label: Any, n_agents: int) -> tuple[np.ndarray, np.ndarray]:
    """Ground-truth roots of labelled graphs.

    Args:
        label: (N, A) int leader labels, -1 unknown (an unknown label ends a chain); a
            label naming the agent itself marks an initiator (data without goals).

    Returns:
        root (N, A) int32 and known (N, A) bool: the chain's top agent follows a goal or
        leads itself (False when it is unknown or the chain runs into a cycle, root -1).
    """
    label = np.asarray(label, np.int64)
    clean = np.where((label >= 0) & (label != np.arange(label.shape[-1])), label, -1)
    try:
        root = root_agent(clean, n_agents)
    except LfgError:  # labels with a cycle: the unchecked variant gives -1 on it
        root = np.asarray(root_agent_unchecked(clean, n_agents))
    top = np.take_along_axis(label, np.maximum(root, 0).astype(np.int64), axis=-1)
    return root, (root >= 0) & ((top >= n_agents) | (top == root))


def faction_counts(
    pred_root: Any, pred_initiator: Any, label: Any, evaluated: Any, n_agents: int
) -> np.ndarray:
    """Counts of one batch of graphs, to sum over batches and pass to `faction_accuracy`.

    Args:
        pred_root: (N, A) int predicted root agents (-1: none).
        pred_initiator: (N, A) bool predicted initiators.
        label: (N, A) int ground-truth leaders (-1 unknown).
        evaluated: (N, A) bool examples (present, labelled agents).

    Returns:
        (6,) float64: examples, root examples, root hits, initiator true positives,
        false positives, false negatives.
    """
    ev = np.asarray(evaluated, bool)
    label = np.asarray(label, np.int64)
    root, known = true_roots(label, n_agents)
    known &= ev
    true_init = initiators(label, n_agents) & ev
    pred_init = np.asarray(pred_initiator, bool) & ev
    out = np.zeros(6)
    out[_N] = ev.sum()
    out[_ROOT_N] = known.sum()
    out[_ROOT_HIT] = (known & (np.asarray(pred_root) == root)).sum()
    out[_TP] = (true_init & pred_init).sum()
    out[_FP] = (~true_init & pred_init).sum()
    out[_FN] = (true_init & ~pred_init).sum()
    return out


def _ratio(a: float, b: float) -> float | None:
    return float(a / b) if b > 0 else None


def faction_accuracy(counts: Any) -> FactionAccuracy:
    """`FactionAccuracy` of summed `faction_counts`.

    Precision TP / (TP + FP), recall TP / (TP + FN), F-score their harmonic mean; None
    when undefined (no predicted / true initiator; F: precision + recall = 0 or either
    undefined).
    """
    c = np.asarray(counts, np.float64)
    p = _ratio(c[_TP], c[_TP] + c[_FP])
    r = _ratio(c[_TP], c[_TP] + c[_FN])
    f = None if p is None or r is None or p + r == 0 else 2 * p * r / (p + r)
    return FactionAccuracy(
        root_accuracy=_ratio(c[_ROOT_HIT], c[_ROOT_N]),
        initiator_precision=p,
        initiator_recall=r,
        initiator_f_score=f,
        n_examples=int(c[_N]),
        n_root_examples=int(c[_ROOT_N]),
        true_positives=int(c[_TP]),
        false_positives=int(c[_FP]),
        false_negatives=int(c[_FN]),
    )
