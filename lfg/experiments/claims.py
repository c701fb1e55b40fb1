"""The paper's claims about the robot, checked under other human models and settings.

A *design* is the small set of games each check plays: one adversarial cell, two
cooperative cells (few and many goals, so "an advantage that grows with m" can be seen),
and the edge task. `run_design` plays it for one human model; `verdicts` turns its numbers
into one verdict per claim, each with the paired test it rests on. The reproduction runs it
for every preset (section "claims") and along every sweep of the human settings (section
"sensitivity").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfg.experiments import paper
from lfg.experiments.stats import paired_difference, paired_rate_difference

LFG_ROWS = paper.LFG_ROWS
PAPER_BASELINES = {
    p for p in paper.ADVERSARIAL_POLICIES + paper.COOPERATIVE_POLICIES if p not in LFG_ROWS
}
ADVERSARIAL_BASELINES = ("random", "to_one_pursuer", "to_farthest_goal")
CLAIMS = {
    "adversarial": "LFG beats random, to_one_pursuer and to_farthest_goal (adversarial)",
    "cooperative": "LFG is competitive with to_target_goal, with an advantage growing with m",
    "edge": "w_{i,r} is higher for LFG than for random (Fig. 7)",
    "blocking": "(check, not a claim) to_one_pursuer is not significantly longer than random",
    "planner": "(ours, not the paper's) a new LFG planner beats every other row in each cell "
    "(issue 10's target: the paper's baselines in 9 of 12 cells, its LFG rows in every cell)",
}


@dataclass(frozen=True)
class Design:
    """What one claims check plays (paired seeds: every policy sees the same games)."""

    adversarial: tuple[tuple[int, int], ...] = ((4, 2),)
    cooperative: tuple[tuple[int, int], ...] = ((4, 2), (4, 5))
    adversarial_games: int = 30
    cooperative_games: int = 60
    edge_tasks: int = 4
    seed: int = 7000  # fresh seeds: not the tables' (100 n + m)
    adversarial_rows: tuple[str, ...] = ()  # extra rows beside the paper's, by task
    cooperative_rows: tuple[str, ...] = ()
    edge_rows: tuple[str, ...] = ()


def design_runs(design: Design) -> tuple[list[tuple], list[tuple[str, int, int, str]]]:
    """The runs of a design (`tasks.group_runs`'s tuples) and their (kind, n, m, policy) keys."""
    runs, keys = [], []
    for kind, shapes, games, pols in (
        (
            "adversarial",
            design.adversarial,
            design.adversarial_games,
            ADVERSARIAL_BASELINES + design.adversarial_rows,
        ),
        (
            "cooperative",
            design.cooperative,
            design.cooperative_games,
            ("to_target_goal", *design.cooperative_rows),
        ),
    ):
        for n, m in shapes:
            for pol in (*LFG_ROWS, *pols):
                runs.append((kind, n, m, games, design.seed + 100 * n + m, pol, None))
                keys.append((kind, n, m, pol))
    return runs, keys


def run_edge_job(
    model_path: str,
    n_tasks: int,
    seed: int,
    steps: int,
    humans: dict[str, Any],
    horizon: int,
    extra: tuple[str, ...] = (),
) -> dict[str, list[float]]:
    """The edge task for LFG_edge ("LFG"), random and `extra` rows: each task's mean w_{i,r}."""
    return run_edge_sweep_job(model_path, n_tasks, seed, steps, [humans], horizon, extra)[0]


def run_edge_sweep_job(
    model_path: str,
    n_tasks: int,
    seed: int,
    steps: int,
    sweep: list[dict[str, Any]],
    horizon: int,
    extra: tuple[str, ...] = (),
) -> list[dict[str, list[float]]]:
    """`run_edge_job` under each preset of `sweep` (`HumanPreset.to_dict()`s), in one
    process: the humans' and the game's numbers are traced, so presets of one structure
    play and are scored by the programs the first one compiled. Returns, per preset in
    order, what `run_edge_job` returns for it."""
    import jax

    from lfg.experiments.edge import edge_policies, run_edge_task
    from lfg.experiments.tasks import _load
    from lfg.humans.presets import from_dict

    model = _load(model_path)
    pols = edge_policies(model, horizon, tuple(extra))
    out = []
    for humans in sweep:
        res = run_edge_task(
            model, pols, n_tasks=n_tasks, seed=seed, steps=steps, humans=from_dict(humans)
        )
        out.append({k: v.w_ir.mean(axis=1).tolist() for k, v in res.items()})
    jax.clear_caches()  # as a cell job: the next job's programs start from the disk cache
    return out


def collect(keys: list[tuple], results: list[dict], edge: dict[str, list[float]]) -> dict:
    """Per-game results of a design: {"cells": {"kind:n:m": {policy: per-game}}, "edge"}."""
    cells: dict[str, dict[str, Any]] = {}
    for (kind, n, m, pol), r in zip(keys, results, strict=True):
        c = cells.setdefault(f"{kind}:{n}:{m}", {"kind": kind, "n": n, "m": m, "raw": {}})
        c["raw"][pol] = r
    return {"cells": cells, "edge": edge}


def _adversarial(cells: list[dict]) -> dict[str, Any]:
    per_cell = []
    for c in cells:
        raw = c["raw"]
        rows = []
        for lfg in LFG_ROWS:
            tests = {
                b: paired_difference(np.array(raw[lfg]["game_time"]), np.array(raw[b]["game_time"]))
                for b in ADVERSARIAL_BASELINES
            }
            rows.append(_rival_row(lfg, tests, "p_ttest"))
        per_cell.append({"cell": f"{c['n']}:{c['m']}", **_best_row(rows)})
    holds = sum(r["beats_all"] for r in per_cell)
    return {"holds": holds == len(per_cell), "cells_holding": holds, "cells": per_cell}


def _cooperative(cells: list[dict]) -> dict[str, Any]:
    per_cell = []
    for c in sorted(cells, key=lambda c: c["m"]):
        raw = c["raw"]
        tests = {
            lfg: paired_rate_difference(
                np.array(raw[lfg]["success"]), np.array(raw["to_target_goal"]["success"])
            )
            for lfg in LFG_ROWS
        }
        lfg, t = max(tests.items(), key=lambda kv: kv[1]["mean"])
        # Competitive: not significantly worse than to_target_goal.
        competitive = not (t["mean"] < 0 and t["significant"])
        per_cell.append(
            {
                "m": c["m"],
                "policy": lfg,
                "difference": t["mean"],
                "p": t["p_mcnemar"],
                "competitive": competitive,
            }
        )
    diffs = [r["difference"] for r in per_cell]
    ms = [r["m"] for r in per_cell]
    slope = float(np.polyfit(ms, diffs, 1)[0]) if len(set(ms)) > 1 else float("nan")
    competitive = all(r["competitive"] for r in per_cell)
    # "An advantage": significant (McNemar, p < 0.05) where the paper says it is largest.
    last = max(per_cell, key=lambda r: r["m"]) if per_cell else None
    advantage = bool(last and last["difference"] > 0 and last["p"] < 0.05)
    return {
        "holds": competitive and slope > 0 and advantage,
        "competitive": competitive,
        "slope_per_goal": slope,
        "advantage_at_max_m": advantage,
        "cells": per_cell,
    }


def _edge(edge: dict[str, list[float]]) -> dict[str, Any]:
    t = paired_difference(np.array(edge["LFG"]), np.array(edge["random"]))
    return {
        "holds": bool(t["mean"] > 0 and t["significant"]),
        "difference": t["mean"],
        "p": t["p_ttest"],
        "lfg": float(np.mean(edge["LFG"])),
        "random": float(np.mean(edge["random"])),
    }


def _blocking(cells: list[dict]) -> dict[str, Any]:
    """The v1 artifact: a robot that chases one human lengthened games by blocking it."""
    per_cell = []
    for c in cells:
        raw = c["raw"]
        t = paired_difference(
            np.array(raw["to_one_pursuer"]["game_time"]), np.array(raw["random"]["game_time"])
        )
        per_cell.append(
            {
                "cell": f"{c['n']}:{c['m']}",
                "difference": t["mean"],
                "p": t["p_ttest"],
                "longer": bool(t["mean"] > 0 and t["significant"]),
            }
        )
    return {"holds": not any(r["longer"] for r in per_cell), "cells": per_cell}


def _is_extra(policy: str) -> bool:
    return policy.startswith("LFG") and policy not in LFG_ROWS


def _planner(cells: list[dict], edge: dict[str, list[float]]) -> dict[str, Any]:
    """Issue 10's target: in each cell, does the best extra LFG row beat every other row (the
    paper's LFG rows and baselines, and our scripted rows; paired, p < 0.05), and does it
    beat the paper's baselines? The edge task counts as one cell, every other robot of it
    a rival."""
    per_cell = []
    for c in sorted(cells, key=lambda c: (c["kind"], c["n"], c["m"])):
        raw = c["raw"]
        metric, diff, p_key = (
            ("game_time", paired_difference, "p_ttest")
            if c["kind"] == "adversarial"
            else ("success", paired_rate_difference, "p_mcnemar")
        )
        rows = [
            _rival_row(
                pol,
                {
                    b: diff(np.array(raw[pol][metric]), np.array(raw[b][metric]))
                    for b in raw
                    if not _is_extra(b)
                },
                p_key,
            )
            for pol in raw
            if _is_extra(pol)
        ]
        if rows:
            per_cell.append({"cell": f"{c['kind']}:{c['n']}:{c['m']}", **_best_row(rows)})
    extra_edge = [k for k in edge if k not in ("LFG", "random") and k.startswith("LFG")]
    for pol in extra_edge:
        tests = {
            b: paired_difference(np.array(edge[pol]), np.array(edge[b]))
            for b in edge
            if b not in extra_edge
        }
        per_cell.append({"cell": "edge", **_rival_row(pol, tests, "p_ttest")})
    held = sum(r["beats_all"] for r in per_cell)
    return {
        "played": bool(per_cell),
        "holds": bool(per_cell) and held == len(per_cell),
        "cells_holding": held,
        "cells_beating_baselines": sum(r["beats_baselines"] for r in per_cell),
        "cells": per_cell,
    }


def _best_row(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Of `_rival_row`s, the first that beats all its rivals, else the best worst margin."""
    return max(rows, key=lambda r: (r["beats_all"], r["worst_margin"]))


def _rival_row(pol: str, tests: dict[str, dict], p_key: str) -> dict[str, Any]:
    """One policy's paired tests against its rivals, summarised: does it beat them all?"""
    worst_name, worst = min(tests.items(), key=lambda kv: kv[1]["mean"])
    won = {b for b, t in tests.items() if t["mean"] > 0 and t["significant"]}
    return {
        "policy": pol,
        "beats_all": won == set(tests),
        # The paper's baselines alone (not its LFG rows, LFG_edge being "LFG", nor ours).
        "beats_baselines": all(b in won for b in tests if b in PAPER_BASELINES),
        "worst_margin": worst["mean"],
        "worst_rival": worst_name,
        "worst_p": max(t[p_key] for t in tests.values()),
        "tests": {b: {"mean": t["mean"], "p": t[p_key]} for b, t in tests.items()},
    }


def refresh_verdicts(results: dict[str, Any]) -> dict[str, Any]:
    """Recompute the verdicts of cached claims and sensitivity sections from their per-game
    results, so that a report always applies the current criteria (no game is replayed)."""
    for pr in (results.get("claims") or {}).get("presets", {}).values():
        pr["verdicts"] = verdicts(pr)
    for sw in (results.get("sensitivity") or {}).get("sweeps", []):
        for point in sw["points"]:
            point["verdicts"] = verdicts(point)
    return results


def verdicts(result: dict[str, Any]) -> dict[str, Any]:
    """One verdict per claim (`CLAIMS`) from `collect`'s output."""
    cells = list(result["cells"].values())
    adv = [c for c in cells if c["kind"] == "adversarial"]
    return {
        "adversarial": _adversarial(adv),
        "cooperative": _cooperative([c for c in cells if c["kind"] == "cooperative"]),
        "edge": _edge(result["edge"]),
        "blocking": _blocking(adv),
        "planner": _planner(cells, result["edge"]),
    }


@dataclass(frozen=True)
class Sweep:
    """One human setting and the values it is swept over (the default value included)."""

    name: str  # a dotted field path of a preset's JSON, e.g. "follow_rule.range"
    values: tuple[float, ...]


SWEEPS = (
    Sweep("body_radius", (0.0, 1.5, 3.0, 6.0)),
    Sweep("follow_rule.range", (12.0, 23.1, 46.0)),
    Sweep("follow_rule.align_cos", (0.0, 0.15, 0.5)),
    Sweep("target_rule.weight", (0.0, 30.0, 120.0)),
    Sweep("target_rule.leader_weight", (0.0, 100.0, 300.0)),
    Sweep("follow_goal_share", (0.25, 0.5, 0.75)),
    Sweep("target_rule.impatience", (0.5, 1.0, 2.0)),
    Sweep("target_rule.hysteresis", (5.0, 20.0, 60.0)),
)


def with_setting(humans: dict[str, Any], name: str, value: float) -> dict[str, Any]:
    """A copy of a preset's JSON with the dotted field `name` set to `value`."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in humans.items()}
    *path, last = name.split(".")
    d = out
    for p in path:
        d = d[p]
    d[last] = value
    return out


def get_setting(humans: dict[str, Any], name: str) -> Any:
    """The value of the dotted field `name` of a preset's JSON; a preset without its own
    body radius plays with the game's (`GameConfig.body_radius`)."""
    d = humans
    for p in name.split("."):
        d = d[p]
    if name == "body_radius" and d is None:
        from lfg.game.config import GameConfig

        return GameConfig.__dataclass_fields__["body_radius"].default
    return d


__all__ = [
    "CLAIMS",
    "SWEEPS",
    "Design",
    "Sweep",
    "collect",
    "design_runs",
    "get_setting",
    "refresh_verdicts",
    "run_edge_job",
    "run_edge_sweep_job",
    "verdicts",
    "with_setting",
]
