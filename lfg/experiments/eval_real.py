"""Leader-follower graphs on real pedestrian scenes without leaders (ETH/UCY groups and
exits; paper Sec. IV-A goal inference). Definitions: docs/evaluation.md.

- `group_coherence_result` -> `GroupCoherence`: how often G* makes a group member follow
  a member of its own group.
- `goal_accuracy_result` -> `GoalAccuracy`: the ultimate goal in G* against where people
  leave the scene.
- `evaluate_real_result` -> `RealEvaluation`: both, for several scorers.

`group_coherence`, `goal_accuracy` and `evaluate_real` return the same results as
JSON-serialisable dicts (`to_dict()`): the `lfg evaluate real --json` contract.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfg.data.compact import is_column_invariant, width_groups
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
    ratio,
    run_scorer,
    strided_graphs,
)
from lfg.graph.present import prune_present

__all__ = [
    "DEFAULT_HORIZONS",
    "DEFAULT_HORIZONS_SECONDS",
    "GoalAccuracy",
    "GoalComparison",
    "GoalComparisonHorizon",
    "GoalHorizon",
    "GroupCoherence",
    "GroupCoherenceComparison",
    "RealEvaluation",
    "evaluate_real",
    "evaluate_real_result",
    "goal_accuracy",
    "goal_accuracy_result",
    "group_coherence",
    "group_coherence_result",
]

DEFAULT_HORIZONS = (10, 25, 50, 100)  # steps before leaving
DEFAULT_HORIZONS_SECONDS = (1.0, 2.0, 4.0, 8.0)  # used when the dataset knows step_seconds


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class GroupCoherence:
    """Group coherence of one score array; the values are None without examples."""

    rate: float | None
    chance: float | None
    lift: float | None
    max_rate: float | None
    n_examples: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "rate": self.rate,
            "chance": self.chance,
            "lift": self.lift,
            "max_rate": self.max_rate,
            "n_examples": self.n_examples,
        }


@dataclass(frozen=True)
class GoalHorizon:
    """Goal accuracy of one score array at one horizon."""

    steps: int
    seconds: float | None
    n_examples: int
    accuracy: float | None
    chance: float | None
    nearest_goal: float | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "steps": self.steps,
            "seconds": self.seconds,
            "n_examples": self.n_examples,
            "accuracy": self.accuracy,
            "chance": self.chance,
            "nearest_goal": self.nearest_goal,
        }


@dataclass(frozen=True)
class GoalAccuracy:
    """Goal accuracy of one score array: means over horizons, then per horizon."""

    accuracy: float | None
    chance: float | None
    nearest_goal: float | None
    n_people: int
    by_horizon: tuple[GoalHorizon, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "accuracy": self.accuracy,
            "chance": self.chance,
            "nearest_goal": self.nearest_goal,
            "n_people": self.n_people,
            "by_horizon": [b.to_dict() for b in self.by_horizon],
        }


@dataclass(frozen=True)
class GroupCoherenceComparison:
    """Group coherence of several scorers: `model` (None without a scorer "model"),
    `baselines` (every other scorer) are rates, `lift` is per scorer."""

    model: float | None
    chance: float | None
    baselines: dict[str, float | None]
    lift: dict[str, float | None]
    max_rate: float | None
    n_examples: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "chance": self.chance,
            "baselines": dict(self.baselines),
            "lift": dict(self.lift),
            "max_rate": self.max_rate,
            "n_examples": self.n_examples,
        }


@dataclass(frozen=True)
class GoalComparisonHorizon:
    """Goal accuracy of several scorers at one horizon (`scorers`: name -> accuracy)."""

    steps: int
    seconds: float | None
    n_examples: int
    chance: float | None
    nearest_goal: float | None
    scorers: dict[str, float | None]

    def to_dict(self) -> dict[str, Any]:
        return {
            "steps": self.steps,
            "seconds": self.seconds,
            "n_examples": self.n_examples,
            "chance": self.chance,
            "nearest_goal": self.nearest_goal,
            "scorers": dict(self.scorers),
        }


@dataclass(frozen=True)
class GoalComparison:
    """Goal accuracy of several scorers, means over horizons: `model` (None without a
    scorer "model"), `baselines` (every other scorer and "nearest_goal")."""

    model: float | None
    chance: float | None
    baselines: dict[str, float | None]
    horizons_steps: tuple[int, ...]
    horizons_seconds: tuple[float, ...] | None
    n_people: int
    by_horizon: tuple[GoalComparisonHorizon, ...]
    average: str = "mean over horizons"

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "chance": self.chance,
            "baselines": dict(self.baselines),
            "average": self.average,
            "horizons_steps": list(self.horizons_steps),
            "horizons_seconds": (
                None if self.horizons_seconds is None else list(self.horizons_seconds)
            ),
            "n_people": self.n_people,
            "by_horizon": [b.to_dict() for b in self.by_horizon],
        }


@dataclass(frozen=True)
class RealEvaluation:
    """Group coherence and goal accuracy of several scorers (`evaluate_real`)."""

    group_coherence: GroupCoherenceComparison
    goal_accuracy: GoalComparison
    method: str
    stride: int
    dataset: DatasetInfo

    def to_dict(self) -> dict[str, Any]:
        return {
            "group_coherence": self.group_coherence.to_dict(),
            "goal_accuracy": self.goal_accuracy.to_dict(),
            "method": self.method,
            "stride": self.stride,
            "dataset": self.dataset.to_dict(),
        }


# --------------------------------------------------------------------- group coherence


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
    g, t = strided_graphs(ds, stride)
    ws, present, mask = dataset_graphs(ds, w, g, t)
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


def _coherence_summary(c: np.ndarray) -> GroupCoherence:
    rate, chance = ratio(c[1], c[0]), ratio(c[2], c[0])
    lift = None if rate is None or not chance else rate / chance
    return GroupCoherence(
        rate=rate, chance=chance, lift=lift, max_rate=ratio(c[3], c[0]), n_examples=int(c[0])
    )


def group_coherence_result(
    ds: Dataset, w: Any, method: str = "greedy", stride: int = 1
) -> GroupCoherence:
    """How often G* makes a group member follow a member of its own group.

    An example is (game, t, agent) with t valid and a multiple of `stride`, the agent
    present and in a group of `ds.meta["groups"][game]` with at least one other member
    present at t. Hit: its leader in G* is another member of its group. Chance: the
    fraction of its candidates (present agents but itself, live goals) that are present
    group mates, i.e. the hit rate of a uniformly random leader. G* is acyclic, so a
    group of n present members has at most n - 1 hits: `max_rate` is the best rate any
    scorer can reach (a chain through the group, its head following a goal or outsider).

    Args:
        w: (G, T, A, A + M) scores.

    Returns:
        `GroupCoherence`: rate, chance (mean over examples), lift (rate / chance),
        max_rate, n_examples; the values are None without examples.
    """
    check_dataset(ds)
    check_method(method)
    stride = check_stride(stride)
    w = as_scores(ds, w)
    gid = _group_ids(ds, range(ds.n_games))
    return _coherence_summary(_coherence_counts(ds, w, gid, method, stride))


def group_coherence(ds: Dataset, w: Any, method: str = "greedy", stride: int = 1) -> dict[str, Any]:
    """`group_coherence_result` as a dict: {"rate", "chance", "lift", "max_rate",
    "n_examples"} (`GroupCoherence.to_dict`)."""
    return group_coherence_result(ds, w, method, stride).to_dict()


# ----------------------------------------------------------------------- goal accuracy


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
        ws, present, _ = dataset_graphs(ds, w, pairs[:, 0], pairs[:, 1])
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
) -> GoalComparison:
    """rows: name -> (n_h, 4) counts; "_position" holds the position baselines."""
    pos = rows["_position"]
    n = pos[:, 0]

    def acc(col: np.ndarray) -> list[float | None]:
        return [ratio(a, b) for a, b in zip(col, n, strict=True)]

    def mean(vals: list[float | None]) -> float | None:
        vv = [v for v in vals if v is not None]
        return float(np.mean(vv)) if vv else None

    by = {name: acc(r[:, 1]) for name, r in rows.items() if name != "_position"}
    nearest, chance = acc(pos[:, 2]), acc(pos[:, 3])
    base = {k: mean(v) for k, v in by.items() if k != "model"}
    base["nearest_goal"] = mean(nearest)
    return GoalComparison(
        model=mean(by["model"]) if "model" in by else None,
        chance=mean(chance),
        baselines=base,
        horizons_steps=tuple(steps),
        horizons_seconds=None if secs is None else tuple(secs),
        n_people=int(n_people),
        by_horizon=tuple(
            GoalComparisonHorizon(
                steps=s,
                seconds=None if secs is None else secs[k],
                n_examples=int(n[k]),
                chance=chance[k],
                nearest_goal=nearest[k],
                scorers={name: v[k] for name, v in by.items()},
            )
            for k, s in enumerate(steps)
        ),
    )


def goal_accuracy_result(
    ds: Dataset,
    w: Any,
    method: str = "greedy",
    horizons: Sequence[int] | None = None,
    horizons_seconds: Sequence[float] | None = None,
) -> GoalAccuracy:
    """Goal inference by transitivity (paper Sec. IV-A) against where people leave.

    For every person who leaves the scene inside their game (absent at the game's last
    valid step), the true goal is the goal nearest to their last present position. At
    each horizon h (steps before that last step, person present then), the prediction is
    the person's ultimate goal in G* (`lfg.graph.ultimate_goal`). Baselines: chance
    1 / (live goals) and the goal nearest to the person's current position.

    Args:
        w: (G, T, A, A + M) scores.
        horizons: steps before leaving; default (10, 25, 50, 100), or, when the dataset
            has `meta["step_seconds"]` and neither is given, `DEFAULT_HORIZONS_SECONDS`.
        horizons_seconds: horizons in seconds (needs `meta["step_seconds"]`).

    Returns:
        `GoalAccuracy`: accuracy, chance, nearest_goal (means over horizons), by_horizon
        (per horizon: steps, seconds, n_examples, accuracy, chance, nearest_goal),
        n_people.
    """
    check_dataset(ds)
    check_method(method)
    w = as_scores(ds, w)
    steps, secs = _horizon_steps(ds, horizons, horizons_seconds)
    ex = _exit_examples(ds, steps)
    c = _goal_counts(ds, w, ex, len(steps), method)
    s = _goal_summary({"_position": c, "model": c}, steps, secs, int(ex["n_people"]))
    return GoalAccuracy(
        accuracy=s.model,
        chance=s.chance,
        nearest_goal=s.baselines["nearest_goal"],
        n_people=s.n_people,
        by_horizon=tuple(
            GoalHorizon(
                steps=b.steps,
                seconds=b.seconds,
                n_examples=b.n_examples,
                accuracy=b.scorers["model"],
                chance=b.chance,
                nearest_goal=b.nearest_goal,
            )
            for b in s.by_horizon
        ),
    )


def goal_accuracy(
    ds: Dataset,
    w: Any,
    method: str = "greedy",
    horizons: Sequence[int] | None = None,
    horizons_seconds: Sequence[float] | None = None,
) -> dict[str, Any]:
    """`goal_accuracy_result` as a dict: {"accuracy", "chance", "nearest_goal",
    "n_people", "by_horizon"} (`GoalAccuracy.to_dict`)."""
    return goal_accuracy_result(ds, w, method, horizons, horizons_seconds).to_dict()


# ------------------------------------------------------------------------ both, scorers


def evaluate_real_result(
    ds: Dataset,
    scorers: Mapping[str, Scorer],
    method: str = "greedy",
    stride: int = 1,
    horizons: Sequence[int] | None = None,
    horizons_seconds: Sequence[float] | None = None,
) -> RealEvaluation:
    """Group coherence and goal accuracy of several scorers on a real scene without
    leaders.

    Scorers run on chunks of whole games. `stride` applies to group coherence (goal
    accuracy prunes exactly the graphs at the horizons). Without `meta["groups"]` group
    coherence has no examples.

    Returns:
        `RealEvaluation`: `group_coherence` (`GroupCoherenceComparison`: hit rates of
        scorer "model" or None and of the baselines, lift per scorer, chance, max_rate,
        n_examples), `goal_accuracy` (`GoalComparison`: means over horizons,
        by_horizon, horizons_steps, horizons_seconds, n_people), `method`, `stride`,
        `dataset`.
    """
    check_dataset(ds)
    check_method(method)
    stride = check_stride(stride)
    scorers = check_scorers(scorers)
    steps, secs = _horizon_steps(ds, horizons, horizons_seconds)
    has_groups = ds.meta.get("groups") is not None
    coh = {name: np.zeros(4) for name in scorers}
    goal_rows = {name: np.zeros((len(steps), 4)) for name in [*scorers, "_position"]}
    n_people = 0
    # Every count below is a sum over games. A column-invariant scorer scores a game the
    # same on just the agent columns it uses, and padded scenes have far fewer pairs there;
    # any other scorer runs on the whole games.
    narrow = {k: fn for k, fn in scorers.items() if is_column_invariant(fn)}
    whole = {k: fn for k, fn in scorers.items() if k not in narrow}
    passes = ([(width_groups(ds), narrow)] if narrow else []) + (
        [([(None, ds)], whole)] if whole else []
    )
    for k, (parts, group) in enumerate(passes):
        count_people = k == 0
        for _, part in parts:
            for sl in chunks(part):
                sub = part.select(sl)
                gid = _group_ids(part, range(sl.start, sl.stop)) if has_groups else None
                ex = _exit_examples(sub, steps)
                if count_people:
                    n_people += int(ex["n_people"])
                    goal_rows["_position"] += _goal_counts(sub, None, ex, len(steps), method)
                for name, fn in group.items():
                    w = run_scorer(fn, name, sub)
                    if gid is not None:
                        coh[name] += _coherence_counts(sub, w, gid, method, stride)
                    goal_rows[name] += _goal_counts(sub, w, ex, len(steps), method)
                    del w
    summ = {k: _coherence_summary(v) for k, v in coh.items()}
    first = next(iter(summ.values()))
    return RealEvaluation(
        group_coherence=GroupCoherenceComparison(
            model=summ["model"].rate if "model" in summ else None,
            chance=first.chance,
            baselines={k: v.rate for k, v in summ.items() if k != "model"},
            lift={k: v.lift for k, v in summ.items()},
            max_rate=first.max_rate,
            n_examples=first.n_examples,
        ),
        goal_accuracy=_goal_summary(goal_rows, steps, secs, n_people),
        method=method,
        stride=stride,
        dataset=DatasetInfo.of(ds),
    )


def evaluate_real(
    ds: Dataset,
    scorers: Mapping[str, Scorer],
    method: str = "greedy",
    stride: int = 1,
    horizons: Sequence[int] | None = None,
    horizons_seconds: Sequence[float] | None = None,
) -> dict[str, Any]:
    """`evaluate_real_result` as a JSON-serialisable dict; the `lfg evaluate real --json`
    contract (`RealEvaluation.to_dict`): `group_coherence` ({"model", "chance",
    "baselines", "lift", "max_rate", "n_examples"}), `goal_accuracy` ({"model",
    "chance", "baselines" (every other scorer and "nearest_goal"), "average",
    "horizons_steps", "horizons_seconds", "n_people", "by_horizon"}), `method`,
    `stride`, `dataset`."""
    return evaluate_real_result(ds, scorers, method, stride, horizons, horizons_seconds).to_dict()
