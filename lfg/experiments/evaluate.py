"""Model-agnostic evaluation of leader-follower graphs (paper Sec. III-B "Evaluating the
Leader-Follower Graph", Table I; Sec. IV-A goal inference). Definitions: docs/evaluation.md.

Everything takes leadership scores w (G, T, A, A + M), or *scorers* `Dataset -> w`
(`lfg.graph.baselines`), so it does not depend on how w was made. Before pruning, w is
restricted to the candidates of each follower (other present agents, live goals) and
renormalised, and absent agents are dropped from the graph (nobody can follow them, so
this leaves the present agents' maximum-likelihood graph G* unchanged).

- `graph_accuracy` / `evaluate_graph`: accuracy of G* against ground-truth leaders.
- `group_coherence` / `goal_accuracy` / `evaluate_real`: real pedestrian scenes
  without leaders (ETH/UCY groups and exits).
- `greedy_vs_exact`: how greedy and exact pruning differ on a dataset's graphs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from lfg.data.dataset import Dataset
from lfg.errors import LfgError
from lfg.graph.compare import compare_greedy_exact
from lfg.graph.exact import prune_exact_unchecked
from lfg.graph.greedy import prune_greedy_jit
from lfg.graph.inference import ultimate_goal
from lfg.graph.prune import PRUNE_METHODS

__all__ = [
    "DEFAULT_HORIZONS",
    "DEFAULT_HORIZONS_SECONDS",
    "evaluate_graph",
    "evaluate_real",
    "goal_accuracy",
    "graph_accuracy",
    "greedy_vs_exact",
    "group_coherence",
    "prune_present",
]

Scorer = Callable[[Dataset], Any]

DEFAULT_HORIZONS = (10, 25, 50, 100)  # steps before leaving
DEFAULT_HORIZONS_SECONDS = (1.0, 2.0, 4.0, 8.0)  # used when the dataset knows step_seconds
# Score entries (T x A x (A + M) per game) per chunk of games in evaluate_*.
CHUNK_ENTRIES = 32_000_000
# Label placeholder in configuration keys for agents that are not evaluated.
_NOT_EVALUATED = -2


# ----------------------------------------------------------------------------- helpers


def _check_ds(ds: Any) -> None:
    if not isinstance(ds, Dataset):
        raise LfgError("ds", f"expected an lfg.data.Dataset, got {type(ds).__name__}")


def _check_method(method: str) -> None:
    if method not in PRUNE_METHODS:
        raise LfgError("method", f"unknown method {method!r}; allowed: 'greedy', 'exact'")


def _check_stride(stride: Any) -> int:
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise LfgError("stride", f"must be an integer >= 1, got {stride!r}")
    return int(stride)


def _as_scores(ds: Dataset, w: Any, field: str = "w") -> np.ndarray:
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


def _graphs(
    ds: Dataset, w: np.ndarray, g: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The graphs at (g[n], t[n]): restricted, renormalised w (N, A, A + M) float32,
    present (N, A) and the candidate mask (N, A, A + M).

    A present follower whose scores put no mass on its candidates gets the uniform row
    over them; a follower with no candidate, the uniform row over the goals.
    """
    a, m = ds.n_agents, ds.n_goals
    present = ds.agent_present[g, t].astype(bool)
    alive = ds.goal_alive[g, t].astype(bool)
    mask = np.concatenate(
        [present[:, None, :] & ~np.eye(a, dtype=bool), np.repeat(alive[:, None, :], a, axis=1)],
        axis=-1,
    )
    ws = w[g, t]  # a copy: fancy indexing
    ws *= mask
    s = ws.sum(axis=-1)
    bad = ~(s > 0)
    ws /= np.where(bad, 1.0, s)[..., None]
    if bad.any():
        n_cand = mask[bad].sum(axis=-1, keepdims=True)
        goals = np.concatenate([np.zeros(a), np.full(m, 1.0 / m)]).astype(np.float32)
        ws[bad] = np.where(n_cand > 0, mask[bad] / np.maximum(n_cand, 1), goals)
    return ws, present, mask


# Greedy runs in blocks of this many graphs (faster than one huge batch); a smaller last
# block is padded to a power of two, so jit compiles few shapes.
_GREEDY_BLOCK = 32768


def _bucket(n: int) -> int:
    return min(_GREEDY_BLOCK, max(1024, 1 << (n - 1).bit_length()))


def _compact(w: np.ndarray, present: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Keep the present agents of each graph: (N, K, K + M) weights, K = most present.

    Returns (wc, sel, sub_present): sel (N, K) original index of compact agent k;
    padding rows (fewer than K present) are one-hot on the first goal, so they are leaves
    that neither method can disagree on.
    """
    n, a = present.shape
    m = w.shape[-1] - a
    # K rounded up to a multiple of 8 (at most A): fewer shapes for jit to compile.
    k = min(a, -(-max(1, int(present.sum(axis=-1).max(initial=0))) // 8) * 8)
    sel = np.argsort(~present, axis=-1, kind="stable")[:, :k]
    sub = np.take_along_axis(present, sel, axis=-1)
    rows = np.take_along_axis(w, sel[:, :, None], axis=1)  # (N, K, A + M)
    agents = np.take_along_axis(rows[:, :, :a], sel[:, None, :], axis=2) * sub[:, None, :]
    wc = np.concatenate([agents, rows[:, :, a:]], axis=-1)
    pad = np.zeros(k + m, wc.dtype)
    pad[k] = 1.0
    wc[~sub] = pad
    return wc, sel, sub


def _prune_compact(wc: np.ndarray, method: str) -> np.ndarray:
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
        w: (N, A, A + M) weights; rows of present agents give 0 to absent agents.
        present: (N, A) bool.
        method: "greedy" or "exact".
        goals: also return the ultimate goals (else None).

    Returns:
        leader (N, A) int32 columns in the full layout and goal (N, A) int32 ultimate
        goal index (`lfg.graph.ultimate_goal`); both -1 for absent agents.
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
        leader = _prune_compact(w, method)
        return leader, (ultimate_goal(leader, a) if goals else None)
    wc, sel, sub = _compact(w, present)
    k = sel.shape[1]
    lc = _prune_compact(wc, method)
    full = np.where(lc < k, np.take_along_axis(sel, np.minimum(lc, k - 1), axis=-1), lc - k + a)
    rows = np.broadcast_to(np.arange(n)[:, None], sel.shape)
    leader[rows[sub], sel[sub]] = full[sub]
    if not goals:
        return leader, None
    goal[rows[sub], sel[sub]] = ultimate_goal(lc, k)[sub]
    return leader, goal


def _strided_graphs(ds: Dataset, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """(g, t) of every valid timestep t = 0, stride, 2 * stride, ..."""
    times = np.arange(0, ds.n_steps, stride)
    g, ti = np.nonzero(ds.valid[:, times])
    return g, times[ti]


def _chunks(ds: Dataset) -> list[slice]:
    per = ds.n_steps * ds.n_agents * (ds.n_agents + ds.n_goals)
    n = max(1, CHUNK_ENTRIES // max(per, 1))
    return [slice(lo, min(lo + n, ds.n_games)) for lo in range(0, ds.n_games, n)]


def _score(scorer: Scorer, name: str, sub: Dataset) -> np.ndarray:
    if not callable(scorer):
        raise LfgError("scorers", f"scorer {name!r} is not callable")
    return _as_scores(sub, scorer(sub), field=f"scorers[{name!r}]")


def _ratio(a: float, b: float) -> float | None:
    return float(a / b) if b > 0 else None


# ------------------------------------------------------------------ accuracy vs labels

# Per configuration: examples, pruned hits, argmax hits, summed chance.
_Counts = dict[tuple[int, ...], np.ndarray]


def _graph_counts(
    ds: Dataset, w: np.ndarray, method: str, stride: int, exclude_robot: bool
) -> tuple[_Counts, int, int]:
    """Counts per configuration, examples dropped (label not a candidate), graphs."""
    g, t = _strided_graphs(ds, stride)
    ws, present, mask = _graphs(ds, w, g, t)
    label = ds.leader[g, t].astype(np.int64)  # (N, A)
    evaluated = present & (label >= 0)
    if exclude_robot:
        evaluated &= ~ds.is_robot.astype(bool)[None, :]
    in_mask = np.take_along_axis(mask, np.clip(label, 0, mask.shape[-1] - 1)[..., None], -1)[..., 0]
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
        return counts, dropped, 0
    leader, _ = prune_present(ws, present, method, goals=False)
    hit = (leader == label) & evaluated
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
    return counts, dropped, int(keep.sum())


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
) -> dict[str, Any]:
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
    out: dict[str, Any] = {
        "accuracy": float(per[:, 0].mean()),
        "accuracy_examples": float(tot[0]),
        "argmax_accuracy": float(per[:, 1].mean()),
        "argmax_accuracy_examples": float(tot[1]),
        "random_accuracy": float(per[:, 2].mean()),
        "random_accuracy_examples": float(tot[2]),
        "headline": "configuration_mean",
        "n_examples": int(n.sum()),
        "n_graphs": int(n_graphs),
        "n_configurations": len(keys),
        "n_dropped_label_not_candidate": int(dropped),
        "method": method,
        "stride": int(stride),
    }
    if per_configuration:
        out["by_configuration"] = [
            {
                "leaders": [int(x) for x in k],
                "n_examples": int(c[0]),
                "accuracy": float(p[0]),
                "argmax_accuracy": float(p[1]),
                "random_accuracy": float(p[2]),
            }
            for k, c, p in sorted(zip(keys, st, per, strict=True), key=lambda x: x[0])
        ]
    return out


def graph_accuracy(
    ds: Dataset,
    w: Any,
    method: str = "greedy",
    stride: int = 1,
    exclude_robot: bool = True,
    per_configuration: bool = False,
) -> dict[str, Any]:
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
        JSON-serialisable dict: `accuracy` (headline: mean over configurations of each
        configuration's accuracy, the paper's "average of all success probabilities for
        all leader-follower graph configurations"), `accuracy_examples` (mean over
        examples), the same pairs for `argmax_accuracy` (row-wise argmax of w, no pruning)
        and `random_accuracy` (chance 1 / (number of candidates) per example), counts,
        `method` and `stride`.
    """
    _check_ds(ds)
    _check_method(method)
    stride = _check_stride(stride)
    w = _as_scores(ds, w)
    counts, dropped, n_graphs = _graph_counts(ds, w, method, stride, exclude_robot)
    return _graph_summary(counts, dropped, n_graphs, method, stride, per_configuration)


def _check_scorers(scorers: Any) -> dict[str, Scorer]:
    if not isinstance(scorers, Mapping) or not scorers:
        raise LfgError("scorers", "expected a non-empty mapping name -> scorer(ds) -> w")
    for name, fn in scorers.items():
        if not isinstance(name, str) or not callable(fn):
            raise LfgError("scorers", f"entry {name!r}: need a str name and a callable scorer")
    return dict(scorers)


def _dataset_info(ds: Dataset) -> dict[str, Any]:
    return {
        "n_games": ds.n_games,
        "n_steps": ds.n_steps,
        "n_agents": ds.n_agents,
        "n_goals": ds.n_goals,
        "source": ds.meta.get("source"),
    }


def evaluate_graph(
    ds: Dataset,
    scorers: Mapping[str, Scorer],
    method: str = "greedy",
    stride: int = 1,
    exclude_robot: bool = True,
    per_configuration: bool = False,
) -> dict[str, Any]:
    """`graph_accuracy` of several scorers; the `lfg evaluate graph --json` contract.

    Scorers run on chunks of whole games (`Dataset.select`) to bound memory.

    Returns:
        JSON-serialisable dict: `accuracy` (scorer "model", None without one),
        `random_accuracy` (chance), `baselines` (name -> accuracy, every other scorer),
        all configuration-averaged (`headline`); `details` (name -> full
        `graph_accuracy` dict), `method`, `stride`, `dataset`.
    """
    _check_ds(ds)
    _check_method(method)
    stride = _check_stride(stride)
    scorers = _check_scorers(scorers)
    details = {}
    for name, fn in scorers.items():
        counts: _Counts = {}
        dropped = n_graphs = 0
        for sl in _chunks(ds):
            sub = ds.select(sl)
            c, d, n = _graph_counts(sub, _score(fn, name, sub), method, stride, exclude_robot)
            _merge(counts, c)
            dropped += d
            n_graphs += n
        details[name] = _graph_summary(counts, dropped, n_graphs, method, stride, per_configuration)
    first = next(iter(details.values()))
    return {
        "accuracy": details["model"]["accuracy"] if "model" in details else None,
        "random_accuracy": first["random_accuracy"],
        "baselines": {k: v["accuracy"] for k, v in details.items() if k != "model"},
        "headline": "configuration_mean",
        "random_accuracy_examples": first["random_accuracy_examples"],
        "n_examples": first["n_examples"],
        "n_configurations": first["n_configurations"],
        "method": method,
        "stride": stride,
        "dataset": _dataset_info(ds),
        "details": details,
    }


# ------------------------------------------------------------------------- real scenes


def _group_ids(ds: Dataset, games: range) -> np.ndarray:
    """(len(games), A) int: index of each agent's group in its game, -1 if none.

    Games index `ds.meta["groups"]` (global game numbers). An agent listed in several
    groups keeps the first.
    """
    groups = ds.meta.get("groups")
    if groups is None:
        raise LfgError(
            "groups", "the dataset has no meta['groups'] (import real scenes with groups)"
        )
    if len(groups) != ds.n_games:
        raise LfgError(
            "groups", f"meta['groups'] has {len(groups)} games, the dataset {ds.n_games}"
        )
    out = np.full((len(games), ds.n_agents), -1, np.int64)
    for row, g in enumerate(games):
        for k, members in enumerate(groups[g]):
            for a in members:
                if not 0 <= int(a) < ds.n_agents:
                    raise LfgError("groups", f"game {g}: agent index {a} out of range")
                if out[row, int(a)] < 0:
                    out[row, int(a)] = k
    return out


def _coherence_counts(
    ds: Dataset, w: np.ndarray, gid: np.ndarray, method: str, stride: int
) -> np.ndarray:
    """[examples, hits, summed chance, most hits possible] of group coherence.

    gid: (G, A) group ids. G* is acyclic, so among n present members of a group at most
    n - 1 follow a mate (one leads the group); summed over the examples that is
    sum of mates / (mates + 1).
    """
    g, t = _strided_graphs(ds, stride)
    ws, present, mask = _graphs(ds, w, g, t)
    grp = gid[g]  # (N, A)
    same = (grp[:, :, None] == grp[:, None, :]) & (grp[:, :, None] >= 0)
    same &= ~np.eye(ds.n_agents, dtype=bool) & present[:, None, :]
    mates = same.sum(axis=-1)  # present group mates of each follower
    ex = present & (grp >= 0) & (mates >= 1)
    keep = ex.any(axis=-1)
    if not keep.any():
        return np.zeros(4)
    ws, present, mask, same, mates, ex = (x[keep] for x in (ws, present, mask, same, mates, ex))
    leader, _ = prune_present(ws, present, method, goals=False)
    is_agent = (leader >= 0) & (leader < ds.n_agents)
    hit = (
        is_agent
        & np.take_along_axis(same, np.clip(leader, 0, ds.n_agents - 1)[..., None], -1)[..., 0]
    )
    chance = mates / np.maximum(mask.sum(axis=-1), 1)
    best = np.where(ex, mates / (mates + 1), 0.0)
    return np.array(
        [ex.sum(), (hit & ex).sum(), np.where(ex, chance, 0.0).sum(), best.sum()], np.float64
    )


def _coherence_summary(c: np.ndarray) -> dict[str, Any]:
    rate, chance = _ratio(c[1], c[0]), _ratio(c[2], c[0])
    lift = None if rate is None or not chance else rate / chance
    return {
        "rate": rate,
        "chance": chance,
        "lift": lift,
        "max_rate": _ratio(c[3], c[0]),
        "n_examples": int(c[0]),
    }


def group_coherence(ds: Dataset, w: Any, method: str = "greedy", stride: int = 1) -> dict[str, Any]:
    """How often G* makes a group member follow a member of its own group.

    An example is (game, t, agent) with t valid and a multiple of `stride`, the agent
    present and in a group of `ds.meta["groups"][game]` with at least one other member
    present at t. Hit: its leader in G* is another member of its group. Chance: the
    fraction of its candidates (present agents but itself, live goals) that are present
    group mates, i.e. the hit rate of a uniformly random leader. G* is acyclic, so a
    group of n present members has at most n - 1 hits: `max_rate` is the best rate any
    scorer can reach (a chain through the group, its head following a goal or outsider).

    Returns:
        {"rate", "chance" (mean over examples), "lift" (rate / chance), "max_rate",
        "n_examples"}; the values are None without examples.
    """
    _check_ds(ds)
    _check_method(method)
    stride = _check_stride(stride)
    w = _as_scores(ds, w)
    gid = _group_ids(ds, range(ds.n_games))
    return _coherence_summary(_coherence_counts(ds, w, gid, method, stride))


def _exit_examples(ds: Dataset, horizons: Sequence[int]) -> dict[str, np.ndarray]:
    """The people who leave the scene inside their game, at each horizon before leaving.

    A person (game g, agent i) leaves at t_exit, their last present valid step, if they
    are absent at the game's last valid step (otherwise they are cut by the window end
    and their exit is unknown). Their exit goal is the goal nearest to p_i(t_exit).
    Example at horizon h: t = t_exit - h >= 0 with the person present at t.
    """
    pv = ds.agent_present.astype(bool) & ds.valid[:, :, None]  # (G, T, A)
    last_valid = ds.length - 1
    seen = pv.any(axis=1)
    t_exit = ds.n_steps - 1 - np.argmax(pv[:, ::-1], axis=1)  # (G, A)
    at_end = pv[np.arange(ds.n_games), last_valid]  # (G, A)
    gg, ii = np.nonzero(seen & ~at_end)
    te = t_exit[gg, ii]
    exit_pos = ds.agent_pos[gg, te, ii]
    exit_goal = np.linalg.norm(ds.goal_pos[gg] - exit_pos[:, None], axis=-1).argmin(axis=-1)
    out = {k: [] for k in ("g", "t", "i", "h", "goal")}
    for hi, h in enumerate(horizons):
        t = te - h
        ok = t >= 0
        ok[ok] = pv[gg[ok], t[ok], ii[ok]]
        for k, v in zip(
            ("g", "t", "i", "h", "goal"),
            (gg[ok], t[ok], ii[ok], np.full(ok.sum(), hi), exit_goal[ok]),
            strict=True,
        ):
            out[k].append(v)
    res = {
        k: np.concatenate(v).astype(np.int64) if v else np.zeros(0, np.int64)
        for k, v in out.items()
    }
    res["n_people"] = np.array(len(gg))
    return res


def _goal_counts(
    ds: Dataset, w: np.ndarray | None, ex: dict[str, np.ndarray], n_h: int, method: str
) -> np.ndarray:
    """(n_h, 4): examples, hits of G*'s ultimate goal, hits of the nearest goal, chance.

    With w None only the position baselines (columns 0, 2, 3) are filled.
    """
    out = np.zeros((n_h, 4))
    if len(ex["g"]) == 0:
        return out
    h = ex["h"]
    out[:, 0] = np.bincount(h, minlength=n_h)
    alive = ds.goal_alive[ex["g"], ex["t"]].astype(bool)  # (E, M)
    d = np.linalg.norm(
        ds.goal_pos[ex["g"]] - ds.agent_pos[ex["g"], ex["t"], ex["i"]][:, None], axis=-1
    )
    nearest = np.where(alive, d, np.inf).argmin(axis=-1)
    out[:, 2] = np.bincount(h, nearest == ex["goal"], n_h)
    out[:, 3] = np.bincount(h, 1.0 / np.maximum(alive.sum(-1), 1), n_h)
    if w is not None:
        pairs, inv = np.unique(np.stack([ex["g"], ex["t"]], 1), axis=0, return_inverse=True)
        ws, present, _ = _graphs(ds, w, pairs[:, 0], pairs[:, 1])
        _, goal = prune_present(ws, present, method)
        pred = goal[inv.reshape(-1), ex["i"]]
        out[:, 1] = np.bincount(h, pred == ex["goal"], n_h)
    return out


def _horizon_steps(
    ds: Dataset, horizons: Sequence[int] | None, horizons_seconds: Sequence[float] | None
) -> tuple[list[int], list[float] | None]:
    step_s = ds.meta.get("step_seconds")
    if horizons is not None and horizons_seconds is not None:
        raise LfgError("horizons", "give horizons (steps) or horizons_seconds, not both")
    if horizons is None and (horizons_seconds is not None or step_s):
        secs = list(horizons_seconds if horizons_seconds is not None else DEFAULT_HORIZONS_SECONDS)
        if not step_s or not float(step_s) > 0:
            raise LfgError("horizons_seconds", "the dataset has no meta['step_seconds']")
        if not secs or any(not float(s) > 0 for s in secs):
            raise LfgError("horizons_seconds", f"must be positive seconds, got {secs}")
        return [max(1, round(float(s) / float(step_s))) for s in secs], [float(s) for s in secs]
    steps = list(DEFAULT_HORIZONS if horizons is None else horizons)
    if not steps or any(
        isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 0 for h in steps
    ):
        raise LfgError("horizons", f"must be integers >= 0 (steps before leaving), got {steps}")
    secs_out = [h * float(step_s) for h in steps] if step_s else None
    return [int(h) for h in steps], secs_out


def _goal_summary(
    rows: dict[str, np.ndarray], steps: list[int], secs: list[float] | None, n_people: int
) -> dict[str, Any]:
    """rows: name -> (n_h, 4) counts; "_position" holds the position baselines."""
    pos = rows["_position"]
    n = pos[:, 0]

    def acc(col: np.ndarray) -> list[float | None]:
        return [_ratio(a, b) for a, b in zip(col, n, strict=True)]

    def mean(vals: list[float | None]) -> float | None:
        vv = [v for v in vals if v is not None]
        return float(np.mean(vv)) if vv else None

    by = {name: acc(r[:, 1]) for name, r in rows.items() if name != "_position"}
    nearest, chance = acc(pos[:, 2]), acc(pos[:, 3])
    base = {k: mean(v) for k, v in by.items() if k != "model"}
    base["nearest_goal"] = mean(nearest)
    return {
        "model": mean(by["model"]) if "model" in by else None,
        "chance": mean(chance),
        "baselines": base,
        "average": "mean over horizons",
        "horizons_steps": steps,
        "horizons_seconds": secs,
        "n_people": int(n_people),
        "by_horizon": [
            {
                "steps": s,
                "seconds": None if secs is None else secs[k],
                "n_examples": int(n[k]),
                "chance": chance[k],
                "nearest_goal": nearest[k],
                "scorers": {name: v[k] for name, v in by.items()},
            }
            for k, s in enumerate(steps)
        ],
    }


def goal_accuracy(
    ds: Dataset,
    w: Any,
    method: str = "greedy",
    horizons: Sequence[int] | None = None,
    horizons_seconds: Sequence[float] | None = None,
) -> dict[str, Any]:
    """Goal inference by transitivity (paper Sec. IV-A) against where people leave.

    For every person who leaves the scene inside their game (absent at the game's last
    valid step), the true goal is the goal nearest to their last present position. At
    each horizon h (steps before that last step, person present then), the prediction is
    the person's ultimate goal in G* (`lfg.graph.ultimate_goal`). Baselines: chance
    1 / (live goals) and the goal nearest to the person's current position.

    Args:
        horizons: steps before leaving; default (10, 25, 50, 100), or, when the dataset
            has `meta["step_seconds"]` and neither is given, `DEFAULT_HORIZONS_SECONDS`.
        horizons_seconds: horizons in seconds (needs `meta["step_seconds"]`).

    Returns:
        {"accuracy", "chance", "nearest_goal"} (means over horizons), "by_horizon"
        (per horizon: steps, seconds, n_examples, accuracy, chance, nearest_goal),
        "n_people".
    """
    _check_ds(ds)
    _check_method(method)
    w = _as_scores(ds, w)
    steps, secs = _horizon_steps(ds, horizons, horizons_seconds)
    ex = _exit_examples(ds, steps)
    c = _goal_counts(ds, w, ex, len(steps), method)
    s = _goal_summary({"_position": c, "model": c}, steps, secs, int(ex["n_people"]))
    return {
        "accuracy": s["model"],
        "chance": s["chance"],
        "nearest_goal": s["baselines"]["nearest_goal"],
        "n_people": s["n_people"],
        "by_horizon": [
            {
                "steps": b["steps"],
                "seconds": b["seconds"],
                "n_examples": b["n_examples"],
                "accuracy": b["scorers"]["model"],
                "chance": b["chance"],
                "nearest_goal": b["nearest_goal"],
            }
            for b in s["by_horizon"]
        ],
    }


def evaluate_real(
    ds: Dataset,
    scorers: Mapping[str, Scorer],
    method: str = "greedy",
    stride: int = 1,
    horizons: Sequence[int] | None = None,
    horizons_seconds: Sequence[float] | None = None,
) -> dict[str, Any]:
    """Group coherence and goal accuracy of several scorers on a real scene without
    leaders; the `lfg evaluate real --json` contract.

    Scorers run on chunks of whole games. `stride` applies to group coherence (goal
    accuracy prunes exactly the graphs at the horizons).

    Returns:
        JSON-serialisable dict with `group_coherence` ({"model", "chance", "baselines",
        "lift", "max_rate", "n_examples"}: hit rates, scorer "model" or None) and `goal_accuracy`
        ({"model", "chance", "baselines" (every other scorer and "nearest_goal"),
        means over horizons, "by_horizon", "horizons_steps", "horizons_seconds",
        "n_people"}), plus `method`, `stride`, `dataset`.
    """
    _check_ds(ds)
    _check_method(method)
    stride = _check_stride(stride)
    scorers = _check_scorers(scorers)
    steps, secs = _horizon_steps(ds, horizons, horizons_seconds)
    has_groups = ds.meta.get("groups") is not None
    coh = {name: np.zeros(4) for name in scorers}
    goal_rows = {name: np.zeros((len(steps), 4)) for name in [*scorers, "_position"]}
    n_people = 0
    for sl in _chunks(ds):
        sub = ds.select(sl)
        gid = _group_ids(ds, range(sl.start, sl.stop)) if has_groups else None
        ex = _exit_examples(sub, steps)
        n_people += int(ex["n_people"])
        goal_rows["_position"] += _goal_counts(sub, None, ex, len(steps), method)
        for name, fn in scorers.items():
            w = _score(fn, name, sub)
            if gid is not None:
                coh[name] += _coherence_counts(sub, w, gid, method, stride)
            goal_rows[name] += _goal_counts(sub, w, ex, len(steps), method)
            del w
    summ = {k: _coherence_summary(v) for k, v in coh.items()}
    first = next(iter(summ.values()))
    return {
        "group_coherence": {
            "model": summ["model"]["rate"] if "model" in summ else None,
            "chance": first["chance"],
            "baselines": {k: v["rate"] for k, v in summ.items() if k != "model"},
            "lift": {k: v["lift"] for k, v in summ.items()},
            "max_rate": first["max_rate"],
            "n_examples": first["n_examples"],
        },
        "goal_accuracy": _goal_summary(goal_rows, steps, secs, n_people),
        "method": method,
        "stride": stride,
        "dataset": _dataset_info(ds),
    }


# -------------------------------------------------------------------- greedy vs exact


def greedy_vs_exact(
    ds: Dataset, w: Any, stride: int = 1, exclude_robot: bool = True
) -> dict[str, Any]:
    """Greedy vs exact pruning on the graphs of a dataset (present agents only).

    Returns:
        {"likelihood": `lfg.graph.compare_greedy_exact` on every valid strided graph,
        restricted to its present agents}; with ground-truth leaders also
        "accuracy_greedy" and "accuracy_exact" (configuration means, as `graph_accuracy`).
    """
    _check_ds(ds)
    stride = _check_stride(stride)
    w = _as_scores(ds, w)
    g, t = _strided_graphs(ds, stride)
    ws, present, _ = _graphs(ds, w, g, t)
    keep = present.any(axis=-1)
    out: dict[str, Any] = {"stride": stride}
    if keep.any():
        wc, _, _ = _compact(ws[keep], present[keep])
        # Graphs where every acyclic assignment has probability 0 (e.g. every goal
        # captured) give -inf - -inf inside the comparison; it excludes them itself.
        with np.errstate(invalid="ignore"):
            out["likelihood"] = compare_greedy_exact(wc.astype(np.float64))
    else:
        out["likelihood"] = None
    if (ds.leader[ds.valid] >= 0).any():
        for method in PRUNE_METHODS:
            acc = graph_accuracy(ds, w, method, stride, exclude_robot)
            out[f"accuracy_{method}"] = acc["accuracy"]
            out[f"accuracy_{method}_examples"] = acc["accuracy_examples"]
    return out
