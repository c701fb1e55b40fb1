"""Evaluating the response-predicting planners (`LFG_plan_*`) against every other policy.

    python -m lfg.experiments.plan_eval --cells adversarial:4:2 cooperative:4:3 --games 30

plays each chosen cell of Tables II-IV for the new planners, the paper's LFG rows, the
baselines and the scripted `lead_from_ahead` on the same games (the
reproduction's seeds: seed + 100 n + m, base seed 0), and the edge task (Fig. 7) for
LFG_plan_edge, LFG_edge, lead_from_ahead and random, and prints a table of means with
spread and the paired p-value of the best new planner against each other policy (paired
t-test on game time, McNemar on success; `lfg.experiments.stats`). `--cells` with no
cells plays the edge task only; `--humans` picks the human-model preset. Tune on other
seeds (`--seed 1000`): docs/planning.md.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from lfg.experiments import paper
from lfg.experiments.stats import (
    paired_difference,
    paired_rate_difference,
    summarize,
    summarize_rate,
)

NEW = ("LFG_plan_closest", "LFG_plan_influential")
BASELINES = {
    "adversarial": ("stay", "random", "to_one_pursuer", "to_farthest_goal"),
    "cooperative": ("stay", "random", "to_target_goal", "to_goal_farthest_player"),
}
# Our scripted rows, rivals of the new planners but not among the paper's baselines.
SCRIPTED = {"adversarial": ("lead_from_ahead",), "cooperative": ("lead_from_ahead",)}


def eval_cell(
    kind: str,
    n: int,
    m: int,
    games: int,
    seed: int,
    model_path: str,
    new: tuple[str, ...] = NEW,
    planner: dict[str, Any] | None = None,
    humans: str | None = None,
) -> dict[str, Any]:
    """Every policy on the same games of one cell; summaries and paired comparisons of
    each new planner against every other policy. planner: settings of the new planners;
    humans: a human-model preset name or JSON file (None: `default`)."""
    from lfg.experiments.tasks import run_cell_job
    from lfg.humans.presets import load_humans

    cell_seed = seed + 100 * n + m
    others = paper.LFG_ROWS + BASELINES[kind] + SCRIPTED[kind]
    rows = [(p, planner) for p in new] + [(p, None) for p in others]
    raw = {}
    preset = load_humans(humans).to_dict()
    # Separate jobs: the planners compile apart from the paper's LFG rows and baselines.
    for group in (rows[: len(new)], rows[len(new) :]):
        out = run_cell_job(kind, n, m, games, cell_seed, group, model_path, humans=preset)
        raw.update({p: o for (p, _), o in zip(group, out, strict=True)})
    metric = "game_time" if kind == "adversarial" else "success"
    summ = summarize if kind == "adversarial" else summarize_rate
    diff = paired_difference if kind == "adversarial" else paired_rate_difference
    summary = {p: summ(np.array(v[metric])) for p, v in raw.items()}
    key = "mean" if kind == "adversarial" else "rate"
    best = max(new, key=lambda p: summary[p][key])
    paired = {
        f"{a} - {b}": diff(np.array(raw[a][metric]), np.array(raw[b][metric]))
        for a in new
        for b in raw
        if b not in new
    }
    wins = all(paired[f"{best} - {b}"]["mean"] > 0 and paired[f"{best} - {b}"]["significant"]
               for b in BASELINES[kind])  # fmt: skip
    return {
        "kind": kind, "n": n, "m": m, "games": games, "seed": cell_seed, "raw": raw,
        "summary": summary, "paired": paired, "best_new": best, "beats_all_baselines": wins,
    }  # fmt: skip


def eval_edge(
    model_path: str,
    tasks: int,
    seed: int,
    planner: dict | None = None,
    humans: str | None = None,
) -> dict:
    """Mean w_{i,r} of LFG_plan_edge, LFG_edge, lead_from_ahead and random on the same edge
    tasks; humans: a human-model preset name or JSON file (None: `default`)."""
    from lfg.experiments.edge import run_edge_task
    from lfg.humans.presets import load_humans
    from lfg.model.checkpoint import load_model
    from lfg.planning.registry import make_policy

    model = load_model(model_path)
    pols = {
        "LFG_plan_edge": make_policy("LFG_plan_edge", "edge", model, **(planner or {})),
        "LFG_edge": make_policy("LFG_edge", "edge", model),
        "lead_from_ahead": make_policy("lead_from_ahead", "edge"),
        "random": make_policy("random", "edge"),
    }
    res = run_edge_task(model, pols, n_tasks=tasks, seed=seed, humans=load_humans(humans))
    per = {k: v.w_ir.mean(axis=1) for k, v in res.items()}
    return {
        "summary": {k: summarize(v) for k, v in per.items()},
        "paired": {
            f"LFG_plan_edge - {b}": paired_difference(per["LFG_plan_edge"], per[b])
            for b in ("LFG_edge", "lead_from_ahead", "random")
        },
    }


def _p(d: dict) -> float:
    return d.get("p_ttest", d.get("p_mcnemar", float("nan")))


def format_table(cells: list[dict], edge: dict | None) -> str:
    """Markdown: one row per cell and policy; the last column compares the cell's best
    new planner with that policy (difference, paired p)."""
    lines = [
        "| cell | policy | mean ± sd (time) / rate [95% CI] | best new minus it (p) |",
        "|---|---|---|---|",
    ]
    for c in cells:
        label = f"{c['kind'][:3]} {c['n']}:{c['m']}"
        best = c["best_new"]
        for p, s in c["summary"].items():
            if "mean" in s:
                v = f"{s['mean']:.1f} ± {s['std']:.1f}"
            else:
                v = f"{s['rate']:.2f} [{s['ci95_low']:.2f}, {s['ci95_high']:.2f}]"
            d = c["paired"].get(f"{best} - {p}")
            cmp = (
                "best new"
                if p == best
                else ("" if d is None else f"{d['mean']:+.2f} ({_p(d):.3f})")
            )
            name = f"**{p}**" if p == best else p
            lines.append(f"| {label} | {name} | {v} | {cmp} |")
        lines.append(
            f"| {label} | beats every baseline (p < 0.05) | {c['beats_all_baselines']} | |"
        )
    if edge:
        for p, s in edge["summary"].items():
            d = edge["paired"].get(f"LFG_plan_edge - {p}")
            cmp = "" if d is None else f"{d['mean']:+.2f} ({_p(d):.3f})"
            lines.append(f"| edge w_ir | {p} | {s['mean']:.2f} ± {s['std']:.2f} | {cmp} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from lfg.experiments.reproduce import parse_cells
    from lfg.models import resolve_model_path

    p = argparse.ArgumentParser(prog="python -m lfg.experiments.plan_eval", description=__doc__)
    p.add_argument(
        "--cells", nargs="*", default=["adversarial:4:2", "cooperative:4:3"], help="none: edge only"
    )
    p.add_argument("--games", type=int, default=30)
    p.add_argument("--seed", type=int, default=0, help="base seed (0: the reproduction's)")
    p.add_argument("--edge-tasks", type=int, default=10, help="0 skips the edge task")
    p.add_argument("--model", default=None, help="model file or shipped name (default 3p)")
    p.add_argument("--planner", default="{}", help="JSON settings of the new planners")
    p.add_argument("--humans", default=None, help="human-model preset or FILE.json")
    p.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    a = p.parse_args(argv)
    from lfg.errors import LfgError
    from lfg.humans.presets import load_humans

    try:
        load_humans(a.humans)  # a bad preset fails here, before any game is played
        cells_spec = parse_cells(tuple(a.cells))
    except LfgError as e:
        print(f"error: {e}")
        return 2
    path = str(resolve_model_path(a.model))
    planner = json.loads(a.planner) or None
    t0 = time.perf_counter()
    cells = []
    for kind, n, m in cells_spec:
        cells.append(eval_cell(kind, n, m, a.games, a.seed, path, planner=planner, humans=a.humans))
        print(f"[{kind}:{n}:{m}] done at {time.perf_counter() - t0:.0f} s", flush=True)
    edge = eval_edge(path, a.edge_tasks, a.seed, planner, a.humans) if a.edge_tasks else None
    print(format_table(cells, edge))
    wins = sum(c["beats_all_baselines"] for c in cells)
    print(f"\nbest new planner beats every baseline in {wins} of {len(cells)} cells; "
          f"{time.perf_counter() - t0:.0f} s")  # fmt: skip
    if a.out:
        from lfg.fileio import atomic_write

        payload = {"cells": cells, "edge": edge}
        atomic_write(a.out, lambda f: f.write_text(json.dumps(payload, default=float)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
