"""Narrower datasets for scoring: each game keeps only the agent columns it uses.

Real scenes are padded to the busiest window's number of people (seq_eth: 73 columns,
4.4 people present on average), and a pairwise scorer pays for every column pair. A game
whose agents are all among k columns scores the same on those k columns alone, since
absent agents are never candidates, for scorers marked `column_invariant` (a scorer
whose numbers round differently on other shapes, and then flip at a tie, is not).
`width_groups` splits a dataset into parts of games of similar width, each narrowed to
its widest game.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from lfg.data.dataset import UNKNOWN_LEADER, Dataset
from lfg.errors import LfgError, check_int

__all__ = [
    "PART_ENTRIES",
    "PER_AGENT_META",
    "column_invariant",
    "is_column_invariant",
    "narrow_agents",
    "used_columns",
    "width_groups",
]

F = TypeVar("F", bound=Callable[..., Any])

# Compiling the scorers for one more shape costs about as much as scoring this many
# entries. Measured on seq_eth: compiling the model, the three baselines and mFLICA for a
# new shape takes about 3.7 s, scoring 0.3-0.75 us per entry. A sweep of 0, 2, 4, 6 and
# 16 M on seq_eth and seq_hotel (docs/evaluation.md) was fastest near 4 M.
PART_ENTRIES = 4_000_000
# Per-game metadata lists indexed by agent column (permuted with the columns).
PER_AGENT_META = frozenset({"ped_ids", "agent_ids"})


def column_invariant(scorer: F) -> F:
    """Mark a scorer whose scores of a game do not depend on the agent columns the game
    never uses (nor on their order), so that it may run on narrowed games."""
    scorer.column_invariant = True  # type: ignore[attr-defined]
    return scorer


def is_column_invariant(scorer: Callable[..., Any]) -> bool:
    """Whether `scorer` (a function, or a bound method of a marked one) is marked."""
    return getattr(scorer, "column_invariant", False) is True


def used_columns(ds: Dataset) -> list[np.ndarray]:
    """Per game, the sorted agent columns present at some recorded step."""
    present = ds.agent_present & ds.valid[:, :, None]
    return [np.flatnonzero(p) for p in present.any(axis=1)]


def narrow_agents(ds: Dataset, columns: np.ndarray) -> Dataset:
    """The games of `ds` on the agent columns `columns` (G, W), a column list per game.

    Scores of the result index agents by position in each game's list, then goals.
    Ground-truth leaders outside a game's list become UNKNOWN_LEADER; `meta["groups"]`
    keeps the listed members of each group (groups of two or more), and per-agent lists
    (`ped_ids`, `agent_ids`) are permuted. Datasets with a robot cannot be narrowed (the
    robot mask is shared by all games).
    """
    cols = np.asarray(columns)
    g, a, m = ds.n_games, ds.n_agents, ds.n_goals
    if cols.ndim != 2 or cols.shape[0] != g or not 1 <= cols.shape[1] <= a:
        raise LfgError("columns", f"expected shape (G={g}, 1..{a}), got {cols.shape}")
    if cols.min() < 0 or cols.max() >= a:
        raise LfgError("columns", f"agent columns must be in 0..{a - 1}")
    if any(len(np.unique(c)) != len(c) for c in cols):
        raise LfgError("columns", "a game lists an agent column twice")
    if ds.is_robot.any():
        raise LfgError("is_robot", "datasets with a robot cannot be narrowed per game")
    w = cols.shape[1]
    # Column map per game: old agent column -> new one (-1: dropped); goals shift to w + k.
    new_of = np.full((g, a + m), -1, np.int64)
    new_of[np.arange(g)[:, None], cols] = np.arange(w)
    new_of[:, a:] = w + np.arange(m)
    take = cols[:, None, :]
    lead = ds.leader.astype(np.int64)
    known = lead >= 0
    lead_new = np.take_along_axis(new_of[:, None, :], np.where(known, lead, 0), axis=2)
    lead_new = np.where(known, lead_new, UNKNOWN_LEADER)
    leader = np.take_along_axis(lead_new, take, axis=2).astype(ds.leader.dtype)
    meta = dict(ds.meta)
    for key in PER_AGENT_META & meta.keys():
        if isinstance(meta[key], list) and len(meta[key]) == g:
            meta[key] = [[row[int(c)] for c in cs] for row, cs in zip(meta[key], cols, strict=True)]
    groups = meta.get("groups")
    if isinstance(groups, list) and len(groups) == g:
        meta["groups"] = [
            [
                kept
                for grp in game
                if len(kept := [int(new_of[k, int(x)]) for x in grp if new_of[k, int(x)] >= 0]) >= 2
            ]
            for k, game in enumerate(groups)
        ]
    return Dataset(
        agent_pos=np.take_along_axis(ds.agent_pos, take[..., None], axis=2),
        agent_present=np.take_along_axis(ds.agent_present, take, axis=2),
        goal_pos=ds.goal_pos,
        goal_alive=ds.goal_alive,
        leader=leader,
        action=np.take_along_axis(ds.action, take, axis=2),
        length=ds.length,
        game_id=ds.game_id,
        is_robot=np.zeros(w, bool),
        meta=meta,
    )


def width_groups(ds: Dataset, part_entries: int = PART_ENTRIES) -> list[tuple[np.ndarray, Dataset]]:
    """(game indices, narrowed games) parts covering every game of `ds` once.

    Games sorted by their number of used columns are cut into runs; each run is narrowed
    to its widest game's used columns (a narrower game fills up with columns it never
    uses). The cut minimises the score entries T x W x (W + M) summed over games plus
    `part_entries` per part, the cost of compiling a scorer for one more shape. A dataset
    with a robot, or one best left whole, is one part: itself.
    """
    check_int(part_entries, "part_entries", 0)
    if ds.is_robot.any():
        return [(np.arange(ds.n_games), ds)]
    a, m, t = ds.n_agents, ds.n_goals, ds.n_steps
    used = used_columns(ds)
    order = np.argsort([len(u) for u in used], kind="stable")
    width = [max(1, len(used[k])) for k in order]
    # best[j]: least cost of the first j sorted games; cut[j]: where its last run starts.
    best = [0.0] + [np.inf] * len(order)
    cut = [0] * (len(order) + 1)
    for j in range(1, len(order) + 1):
        w = width[j - 1]
        for i in range(j):
            c = best[i] + (j - i) * t * w * (w + m) + part_entries
            if c < best[j]:
                best[j], cut[j] = c, i
    runs = []
    j = len(order)
    while j > 0:
        runs.append((cut[j], j))
        j = cut[j]
    if len(runs) == 1 and width[-1] == a:
        return [(np.arange(ds.n_games), ds)]
    parts = []
    for i, j in reversed(runs):
        games = np.sort(order[i:j])
        w = width[j - 1]
        cols = []
        for k in games:
            unused = np.setdiff1d(np.arange(a), used[k], assume_unique=True)
            cols.append(np.concatenate([used[k], unused])[:w])
        parts.append((games, narrow_agents(ds.select(games), np.stack(cols))))
    return parts
