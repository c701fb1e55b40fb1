"""Accuracy of the pruned graph G* against ground-truth leaders (paper Sec. III-B,
Table I). Definitions: docs/evaluation.md.

- `graph_accuracy_result` -> `GraphAccuracy`: one score array w (G, T, A, A + M).
- `evaluate_graph_result` -> `GraphEvaluation`: several scorers, run on chunks of games.

Both also give faction metrics (`lfg.graph.factions`): the accuracy of each agent's root
and the precision / recall / F-score of the initiators in G*, and, for *faction scorers*
(`Dataset -> (root, initiator)`, e.g. `lfg.graph.mflica.mflica_factions`), of their own
roots and initiators.

`graph_accuracy` and `evaluate_graph` return the same results as JSON-serialisable dicts
(`to_dict()`): the `lfg evaluate graph --json` contract.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfg.data.dataset import Dataset
from lfg.errors import LfgError
from lfg.experiments.eval_common import (
    DatasetInfo,
    Scorer,
    as_scores,
    check_dataset,
    check_method,
    check_scorers,
    check_stride,
    chunks,
    dataset_graphs,
    run_scorer,
    strided_graphs,
)
from lfg.graph.factions import FactionAccuracy, faction_accuracy, faction_counts, initiators
from lfg.graph.inference import root_agent
from lfg.graph.present import candidates, prune_present

__all__ = [
    "ConfigurationAccuracy",
    "FactionScorer",
    "GraphAccuracy",
    "GraphEvaluation",
    "evaluate_graph",
    "evaluate_graph_result",
    "graph_accuracy",
    "graph_accuracy_result",
]

# Label placeholder in configuration keys for agents that are not evaluated.
_NOT_EVALUATED = -2

# Per configuration: examples, pruned hits, argmax hits, summed chance.
_Counts = dict[tuple[int, ...], np.ndarray]

# Dataset -> (root (G, T, A) int, -1 none; initiator (G, T, A) bool).
FactionScorer = Callable[[Dataset], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class ConfigurationAccuracy:
    """The rates of one configuration (tuple of ground-truth leaders, -2: not evaluated)."""

    leaders: tuple[int, ...]
    n_examples: int
    accuracy: float
    argmax_accuracy: float
    random_accuracy: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "leaders": list(self.leaders),
            "n_examples": self.n_examples,
            "accuracy": self.accuracy,
            "argmax_accuracy": self.argmax_accuracy,
            "random_accuracy": self.random_accuracy,
        }


@dataclass(frozen=True)
class GraphAccuracy:
    """Accuracy of G* for one score array (`graph_accuracy`).

    Each rate comes as a configuration mean (`accuracy`, the headline) and an example
    mean (`*_examples`): `accuracy` for pruned G*, `argmax_accuracy` for the row-wise
    argmax of w, `random_accuracy` for chance (1 / candidates). `by_configuration` is None
    unless asked for. `factions`: root accuracy and initiator precision / recall /
    F-score of G* (example means).
    """

    accuracy: float
    accuracy_examples: float
    argmax_accuracy: float
    argmax_accuracy_examples: float
    random_accuracy: float
    random_accuracy_examples: float
    n_examples: int
    n_graphs: int
    n_configurations: int
    n_dropped_label_not_candidate: int
    method: str
    stride: int
    by_configuration: tuple[ConfigurationAccuracy, ...] | None = None
    headline: str = "configuration_mean"
    factions: FactionAccuracy | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "accuracy": self.accuracy,
            "accuracy_examples": self.accuracy_examples,
            "argmax_accuracy": self.argmax_accuracy,
            "argmax_accuracy_examples": self.argmax_accuracy_examples,
            "random_accuracy": self.random_accuracy,
            "random_accuracy_examples": self.random_accuracy_examples,
            "headline": self.headline,
            "n_examples": self.n_examples,
            "n_graphs": self.n_graphs,
            "n_configurations": self.n_configurations,
            "n_dropped_label_not_candidate": self.n_dropped_label_not_candidate,
            "method": self.method,
            "stride": self.stride,
        }
        if self.by_configuration is not None:
            out["by_configuration"] = [c.to_dict() for c in self.by_configuration]
        if self.factions is not None:
            out["factions"] = self.factions.to_dict()
        return out


@dataclass(frozen=True)
class GraphEvaluation:
    """`graph_accuracy` of several scorers (`evaluate_graph`).

    `accuracy` is the scorer named "model" (None without one), `baselines` every other
    scorer's accuracy, `random_accuracy` chance; all configuration means. `details` holds
    each scorer's full `GraphAccuracy`. `factions`: every scorer's G* faction metrics
    (as in `details`), then those of each faction scorer's own roots and initiators.
    """

    accuracy: float | None
    random_accuracy: float
    baselines: dict[str, float]
    random_accuracy_examples: float
    n_examples: int
    n_configurations: int
    method: str
    stride: int
    dataset: DatasetInfo
    details: dict[str, GraphAccuracy]
    headline: str = "configuration_mean"
    factions: dict[str, FactionAccuracy] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "accuracy": self.accuracy,
            "random_accuracy": self.random_accuracy,
            "baselines": dict(self.baselines),
            "headline": self.headline,
            "random_accuracy_examples": self.random_accuracy_examples,
            "n_examples": self.n_examples,
            "n_configurations": self.n_configurations,
            "method": self.method,
            "stride": self.stride,
            "dataset": self.dataset.to_dict(),
            "details": {k: v.to_dict() for k, v in self.details.items()},
            "factions": {k: v.to_dict() for k, v in self.factions.items()},
        }


def _labelled(
    ds: Dataset, present: np.ndarray, mask: np.ndarray, label: np.ndarray, exclude_robot: bool
) -> tuple[np.ndarray, np.ndarray]:
    """(N, A) labelled agents (present, label known, not a robot unless asked) and
    whether their label is a candidate."""
    evaluated = present & (label >= 0)
    if exclude_robot:
        evaluated &= ~ds.is_robot.astype(bool)[None, :]
    in_mask = np.take_along_axis(mask, np.clip(label, 0, mask.shape[-1] - 1)[..., None], -1)[..., 0]
    if ds.n_goals == 0:
        # Goal-less labels name an initiator by its own index (lfg.graph.factions): that
        # is always a possible answer, the one pruning gives as leader -1.
        in_mask |= label == np.arange(ds.n_agents)
    return evaluated, in_mask


def _graph_counts(
    ds: Dataset, w: np.ndarray, method: str, stride: int, exclude_robot: bool
) -> tuple[_Counts, int, int, np.ndarray]:
    """Counts per configuration, examples dropped (label not a candidate), graphs,
    faction counts (`faction_counts`)."""
    g, t = strided_graphs(ds, stride)
    ws, present, mask = dataset_graphs(ds, w, g, t)
    label = ds.leader[g, t].astype(np.int64)  # (N, A)
    evaluated, in_mask = _labelled(ds, present, mask, label, exclude_robot)
    own = np.arange(ds.n_agents)
    dropped = int((evaluated & ~in_mask).sum())
    # The configuration is fixed before dropping, so a captured goal at a game's last
    # step does not make that step a configuration of its own.
    keys = np.where(evaluated, label, _NOT_EVALUATED)
    evaluated &= in_mask
    keep = evaluated.any(axis=-1)
    if not keep.all():
        ws, present, mask, label, evaluated, keys = (
            x[keep] for x in (ws, present, mask, label, evaluated, keys)
        )
    counts: _Counts = {}
    if not keep.any():
        return counts, dropped, 0, np.zeros(6)
    leader, _ = prune_present(ws, present, method, goals=False)
    if ds.n_goals == 0:
        leader_or_own = np.where((leader < 0) & present, own, leader)
    else:
        leader_or_own = leader
    fac = faction_counts(
        root_agent(leader, ds.n_agents),
        initiators(leader_or_own, ds.n_agents),
        label,
        evaluated,
        ds.n_agents,
    )
    hit = (leader_or_own == label) & evaluated
    arg_hit = (ws.argmax(axis=-1) == label) & evaluated
    chance = np.where(evaluated, 1.0 / np.maximum(mask.sum(axis=-1), 1), 0.0)
    uniq, inv = _unique_rows(keys, ds.n_agents + ds.n_goals)
    stats = np.stack(
        [
            np.bincount(inv, evaluated.sum(-1), len(uniq)),
            np.bincount(inv, hit.sum(-1), len(uniq)),
            np.bincount(inv, arg_hit.sum(-1), len(uniq)),
            np.bincount(inv, chance.sum(-1), len(uniq)),
        ],
        axis=1,
    )
    for key, row in zip(map(tuple, uniq.tolist()), stats, strict=True):
        counts[key] = row
    return counts, dropped, int(keep.sum()), fac


def _own_faction_counts(
    ds: Dataset, fn: FactionScorer, name: str, stride: int, exclude_robot: bool
) -> np.ndarray:
    """`faction_counts` of a faction scorer's own roots and initiators, on the examples
    of `graph_accuracy` (labels that are candidates)."""
    root, init = fn(ds)
    shape = (ds.n_games, ds.n_steps, ds.n_agents)
    root, init = np.asarray(root), np.asarray(init)
    if root.shape != shape or init.shape != shape:
        raise LfgError(
            "faction_scorers",
            f"{name!r} must return root and initiator of shape (G, T, A) = {shape}, got "
            f"{root.shape} and {init.shape}",
        )
    g, t = strided_graphs(ds, stride)
    present = ds.agent_present[g, t].astype(bool)
    mask = candidates(present, ds.goal_alive[g, t].astype(bool))
    label = ds.leader[g, t].astype(np.int64)
    evaluated, in_mask = _labelled(ds, present, mask, label, exclude_robot)
    return faction_counts(root[g, t], init[g, t], label, evaluated & in_mask, ds.n_agents)


def _unique_rows(keys: np.ndarray, n_cols: int) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(keys, axis=0, return_inverse=True), via one int64 code per row when the
    labels (>= -2, < n_cols) fit (a 1-D unique is much faster)."""
    base = n_cols + 2
    if keys.shape[1] * np.log2(base) < 62:
        code = ((keys + 2) * base ** np.arange(keys.shape[1], dtype=np.int64)).sum(axis=1)
        _, first, inv = np.unique(code, return_index=True, return_inverse=True)
        return keys[first], inv.reshape(-1)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    return uniq, inv.reshape(-1)


def _merge(into: _Counts, new: _Counts) -> None:
    for k, v in new.items():
        into[k] = into[k] + v if k in into else v.copy()


def _graph_summary(
    counts: _Counts,
    dropped: int,
    n_graphs: int,
    method: str,
    stride: int,
    per_configuration: bool,
    fac: np.ndarray,
) -> GraphAccuracy:
    if not counts:
        raise LfgError(
            "leader",
            "no evaluable example: the dataset has no known ground-truth leader for a "
            "present agent (real scenes: use evaluate_real)",
        )
    keys = list(counts)
    st = np.array([counts[k] for k in keys], np.float64)  # (C, 4)
    n = st[:, 0]
    per = st[:, 1:] / n[:, None]  # per-configuration accuracy, argmax accuracy, chance
    tot = st[:, 1:].sum(axis=0) / n.sum()
    by = None
    if per_configuration:
        by = tuple(
            ConfigurationAccuracy(
                leaders=tuple(int(x) for x in k),
                n_examples=int(c[0]),
                accuracy=float(p[0]),
                argmax_accuracy=float(p[1]),
                random_accuracy=float(p[2]),
            )
            for k, c, p in sorted(zip(keys, st, per, strict=True), key=lambda x: x[0])
        )
    return GraphAccuracy(
        accuracy=float(per[:, 0].mean()),
        accuracy_examples=float(tot[0]),
        argmax_accuracy=float(per[:, 1].mean()),
        argmax_accuracy_examples=float(tot[1]),
        random_accuracy=float(per[:, 2].mean()),
        random_accuracy_examples=float(tot[2]),
        n_examples=int(n.sum()),
        n_graphs=int(n_graphs),
        n_configurations=len(keys),
        n_dropped_label_not_candidate=int(dropped),
        method=method,
        stride=int(stride),
        by_configuration=by,
        factions=faction_accuracy(fac),
    )


def graph_accuracy_result(
    ds: Dataset,
    w: Any,
    method: str = "greedy",
    stride: int = 1,
    exclude_robot: bool = True,
    per_configuration: bool = False,
) -> GraphAccuracy:
    """Accuracy of the pruned graph G* against ground-truth leaders (paper Table I).

    An example is (game, t, agent) with t < length, t a multiple of `stride`, the agent
    present, its label known (>= 0) and a candidate at t (a present agent or a live goal;
    others are counted in `n_dropped_label_not_candidate`), robots excluded unless
    `exclude_robot=False`. G* is pruned at every such t. A *configuration* is the tuple of
    ground-truth leaders of the present, labelled, non-robot agents of a graph (others:
    -2).

    Args:
        ds: dataset with ground-truth `leader`.
        w: (G, T, A, A + M) scores (restricted to candidates and renormalised here).
        method: "greedy" (paper) or "exact" pruning.
        stride: prune every `stride`-th step.
        per_configuration: also return `by_configuration` (one entry per configuration).

    Returns:
        `GraphAccuracy`: `accuracy` (headline: mean over configurations of each
        configuration's accuracy, the paper's "average of all success probabilities for
        all leader-follower graph configurations"), `accuracy_examples` (mean over
        examples), the same pairs for `argmax_accuracy` (row-wise argmax of w, no pruning)
        and `random_accuracy` (chance 1 / (number of candidates) per example), counts,
        `method` and `stride`, `factions` (root accuracy and initiators of G*,
        `lfg.graph.factions`).
    """
    check_dataset(ds)
    check_method(method)
    stride = check_stride(stride)
    w = as_scores(ds, w)
    counts, dropped, n_graphs, fac = _graph_counts(ds, w, method, stride, exclude_robot)
    return _graph_summary(counts, dropped, n_graphs, method, stride, per_configuration, fac)


def graph_accuracy(
    ds: Dataset,
    w: Any,
    method: str = "greedy",
    stride: int = 1,
    exclude_robot: bool = True,
    per_configuration: bool = False,
) -> dict[str, Any]:
    """`graph_accuracy_result` as a JSON-serialisable dict (`GraphAccuracy.to_dict`)."""
    return graph_accuracy_result(ds, w, method, stride, exclude_robot, per_configuration).to_dict()


def _check_faction_scorers(fs: Any) -> dict[str, FactionScorer]:
    if fs is None:
        return {}
    if not isinstance(fs, Mapping):
        raise LfgError("faction_scorers", "expected a mapping name -> fn(ds) -> (root, initiator)")
    for name, fn in fs.items():
        if not isinstance(name, str) or not callable(fn):
            raise LfgError("faction_scorers", f"entry {name!r}: need a str name and a callable")
    return dict(fs)


def evaluate_graph_result(
    ds: Dataset,
    scorers: Mapping[str, Scorer],
    method: str = "greedy",
    stride: int = 1,
    exclude_robot: bool = True,
    per_configuration: bool = False,
    faction_scorers: Mapping[str, FactionScorer] | None = None,
) -> GraphEvaluation:
    """`graph_accuracy_result` of several scorers.

    Scorers run on chunks of whole games (`Dataset.select`) to bound memory.

    Args:
        faction_scorers: name -> fn(ds) -> (root (G, T, A) int, initiator (G, T, A)
            bool), methods with their own factions (`lfg.graph.mflica.mflica_factions`);
            scored on the same examples. Their names must differ from the scorers'.

    Returns:
        `GraphEvaluation`: `accuracy` (scorer "model", None without one),
        `random_accuracy` (chance), `baselines` (name -> accuracy, every other scorer),
        all configuration-averaged (`headline`); `details` (name -> `GraphAccuracy`),
        `method`, `stride`, `dataset`, `factions` (name -> `FactionAccuracy`: every
        scorer's G*, then every faction scorer).
    """
    check_dataset(ds)
    check_method(method)
    stride = check_stride(stride)
    scorers = check_scorers(scorers)
    own = _check_faction_scorers(faction_scorers)
    clash = set(own) & set(scorers)
    if clash:
        raise LfgError("faction_scorers", f"names also used by scorers: {sorted(clash)}")
    details: dict[str, GraphAccuracy] = {}
    for name, fn in scorers.items():
        counts: _Counts = {}
        dropped = n_graphs = 0
        fac = np.zeros(6)
        for sl in chunks(ds):
            sub = ds.select(sl)
            c, d, n, f = _graph_counts(
                sub, run_scorer(fn, name, sub), method, stride, exclude_robot
            )
            _merge(counts, c)
            dropped += d
            n_graphs += n
            fac += f
        details[name] = _graph_summary(
            counts, dropped, n_graphs, method, stride, per_configuration, fac
        )
    factions = {k: v.factions for k, v in details.items() if v.factions is not None}
    for name, fn in own.items():
        fac = np.zeros(6)
        for sl in chunks(ds):
            fac += _own_faction_counts(ds.select(sl), fn, name, stride, exclude_robot)
        factions[name] = faction_accuracy(fac)
    first = next(iter(details.values()))
    return GraphEvaluation(
        accuracy=details["model"].accuracy if "model" in details else None,
        random_accuracy=first.random_accuracy,
        baselines={k: v.accuracy for k, v in details.items() if k != "model"},
        random_accuracy_examples=first.random_accuracy_examples,
        n_examples=first.n_examples,
        n_configurations=first.n_configurations,
        method=method,
        stride=stride,
        dataset=DatasetInfo.of(ds),
        details=details,
        factions=factions,
    )


def evaluate_graph(
    ds: Dataset,
    scorers: Mapping[str, Scorer],
    method: str = "greedy",
    stride: int = 1,
    exclude_robot: bool = True,
    per_configuration: bool = False,
    faction_scorers: Mapping[str, FactionScorer] | None = None,
) -> dict[str, Any]:
    """`evaluate_graph_result` as a JSON-serialisable dict; the `lfg evaluate graph
    --json` contract (`GraphEvaluation.to_dict`): `accuracy`, `random_accuracy`,
    `baselines`, `headline`, `random_accuracy_examples`, `n_examples`,
    `n_configurations`, `method`, `stride`, `dataset`, `details` (name -> the
    `graph_accuracy` dict), `factions` (name -> `FactionAccuracy.to_dict`)."""
    return evaluate_graph_result(
        ds, scorers, method, stride, exclude_robot, per_configuration, faction_scorers
    ).to_dict()
