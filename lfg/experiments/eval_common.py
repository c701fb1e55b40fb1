"""Shared pieces of the leader-follower graph evaluations (`lfg.experiments.evaluate`).

Input checks, the scores contract of the evaluations (any scorer `Dataset -> w`, w of
shape (G, T, A, A + M)), the graphs at chosen (game, step) pairs restricted to their
candidates (`lfg.graph.present`), chunking of datasets, and `DatasetInfo`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfg.data.dataset import Dataset
from lfg.errors import LfgError, check_int
from lfg.graph.present import restrict_to_candidates
from lfg.graph.prune import PRUNE_METHODS

__all__ = [
    "CHUNK_ENTRIES",
    "DatasetInfo",
    "Scorer",
    "as_scores",
    "check_dataset",
    "check_method",
    "check_scorers",
    "check_stride",
    "chunks",
    "dataset_graphs",
    "ratio",
    "run_scorer",
    "strided_graphs",
]

Scorer = Callable[[Dataset], Any]

# Score entries (T x A x (A + M) per game) per chunk of games in evaluate_*.
CHUNK_ENTRIES = 32_000_000


@dataclass(frozen=True)
class DatasetInfo:
    """The size and source of an evaluated dataset (the `dataset` entry of results)."""

    n_games: int
    n_steps: int
    n_agents: int
    n_goals: int
    source: Any

    @classmethod
    def of(cls, ds: Dataset) -> DatasetInfo:
        return cls(ds.n_games, ds.n_steps, ds.n_agents, ds.n_goals, ds.meta.get("source"))

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_games": self.n_games,
            "n_steps": self.n_steps,
            "n_agents": self.n_agents,
            "n_goals": self.n_goals,
            "source": self.source,
        }


def check_dataset(ds: Any) -> None:
    if not isinstance(ds, Dataset):
        raise LfgError("ds", f"expected an lfg.data.Dataset, got {type(ds).__name__}")


def check_method(method: str) -> None:
    if method not in PRUNE_METHODS:
        raise LfgError("method", f"unknown method {method!r}; allowed: 'greedy', 'exact'")


def check_stride(stride: Any) -> int:
    return check_int(stride, "stride")


def check_scorers(scorers: Any) -> dict[str, Scorer]:
    if not isinstance(scorers, Mapping) or not scorers:
        raise LfgError("scorers", "expected a non-empty mapping name -> scorer(ds) -> w")
    for name, fn in scorers.items():
        if not isinstance(name, str) or not callable(fn):
            raise LfgError("scorers", f"entry {name!r}: need a str name and a callable scorer")
    return dict(scorers)


def as_scores(ds: Dataset, w: Any, field: str = "w") -> np.ndarray:
    """w as float32 (G, T, A, A + M), finite and >= 0 (rows are renormalised later)."""
    try:
        arr = np.asarray(w, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise LfgError(field, f"scores are not a numeric array: {e}") from None
    shape = (ds.n_games, ds.n_steps, ds.n_agents, ds.n_agents + ds.n_goals)
    if arr.shape != shape:
        raise LfgError(
            field, f"expected scores of shape (G, T, A, A + M) = {shape}, got {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise LfgError(field, "scores contain NaN or infinite values")
    if (arr < 0).any():
        raise LfgError(field, "scores must be >= 0")
    return arr


def run_scorer(scorer: Scorer, name: str, sub: Dataset) -> np.ndarray:
    """The checked scores of `scorer` on `sub`; errors name `scorers[name]`."""
    if not callable(scorer):
        raise LfgError("scorers", f"scorer {name!r} is not callable")
    return as_scores(sub, scorer(sub), field=f"scorers[{name!r}]")


def dataset_graphs(
    ds: Dataset, w: np.ndarray, g: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The graphs at (g[n], t[n]): restricted, renormalised w (N, A, A + M) float32,
    present (N, A) and the candidate mask (N, A, A + M) (`restrict_to_candidates`).

    w: (G, T, A, A + M) float32 scores (`as_scores`).
    """
    present = ds.agent_present[g, t].astype(bool)
    alive = ds.goal_alive[g, t].astype(bool)
    # w[g, t] is a copy (fancy indexing), so it may be overwritten.
    ws, mask = restrict_to_candidates(w[g, t], present, alive, overwrite=True)
    return ws, present, mask


def strided_graphs(ds: Dataset, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """(g, t) of every valid timestep t = 0, stride, 2 * stride, ..."""
    times = np.arange(0, ds.n_steps, stride)
    g, ti = np.nonzero(ds.valid[:, times])
    return g, times[ti]


def chunks(ds: Dataset) -> list[slice]:
    """Slices of whole games with at most about `CHUNK_ENTRIES` score entries each."""
    per = ds.n_steps * ds.n_agents * (ds.n_agents + ds.n_goals)
    n = max(1, CHUNK_ENTRIES // max(per, 1))
    return [slice(lo, min(lo + n, ds.n_games)) for lo in range(0, ds.n_games, n)]


def ratio(a: float, b: float) -> float | None:
    """a / b as a float, None when b is not positive."""
    return float(a / b) if b > 0 else None
