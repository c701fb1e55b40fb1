"""Choosing the planner's look-ahead k (and decision rate) by experiment.

    python -m lfg.experiments.horizon --out out/horizon.json

plays the edge task (mean w_{i,r}), one adversarial cell (mean game time) and one
cooperative cell (success rate) for every k, all on the same seeds, with the shipped
3-player model, and prints a table with standard errors. docs/planning.md reports it.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from lfg.experiments.edge import run_edge_task
from lfg.experiments.tasks import CellSpec, run_cell
from lfg.fileio import atomic_write
from lfg.planning.registry import make_policy


def sweep(
    model: Any,
    horizons: tuple[int, ...] = (10, 20, 40),
    replans: tuple[int, ...] = (1, 10),
    edge_tasks: int = 10,
    adversarial: tuple[int, int, int] = (4, 2, 50),
    cooperative: tuple[int, int, int] = (4, 3, 100),
    seed: int = 0,
) -> list[dict[str, Any]]:
    """One row per (k, replan_every): edge w_{i,r}, adversarial time, cooperative success.

    adversarial / cooperative: (players, goals, games) of the cell.
    """
    rows = []
    adv = CellSpec("adversarial", *adversarial, seed=seed)
    coop = CellSpec("cooperative", *cooperative, seed=seed)
    for every in replans:
        for k in horizons:
            kw = {"horizon": k, "replan_every": every}
            t0 = time.perf_counter()
            edge = run_edge_task(
                model, {"p": make_policy("LFG_edge", "edge", model, **kw)}, edge_tasks, seed
            )["p"].w_ir.mean(axis=1)
            a = run_cell(adv, {"p": make_policy("LFG_closest_pursuer", "adversarial", model, **kw)})
            c = run_cell(
                coop, {"p": make_policy("LFG_closest_pursuer", "cooperative", model, **kw)}
            )
            gt, ok = a["p"].game_time.astype(float), c["p"].success.astype(float)
            rows.append(
                {
                    "horizon": k,
                    "replan_every": every,
                    "edge_w_ir": float(edge.mean()),
                    "edge_se": float(edge.std(ddof=1) / np.sqrt(len(edge))),
                    "adversarial_time": float(gt.mean()),
                    "adversarial_se": float(gt.std(ddof=1) / np.sqrt(len(gt))),
                    "cooperative_success": float(ok.mean()),
                    "cooperative_se": float(ok.std(ddof=1) / np.sqrt(len(ok))),
                    "wall_s": round(time.perf_counter() - t0, 1),
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    from lfg.model.checkpoint import load_model
    from lfg.models import resolve_model_path

    p = argparse.ArgumentParser(prog="python -m lfg.experiments.horizon", description=__doc__)
    p.add_argument("--model", default=None, help="model file or shipped name (default 3p)")
    p.add_argument("--horizons", default="10,20,40")
    p.add_argument("--replans", default="1,10")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("out/horizon.json"))
    a = p.parse_args(argv)
    model = load_model(resolve_model_path(a.model))
    ints = lambda s: tuple(int(x) for x in s.split(","))  # noqa: E731
    rows = sweep(model, ints(a.horizons), ints(a.replans), seed=a.seed)
    atomic_write(a.out, lambda f: f.write_text(json.dumps(rows, indent=1)))
    print("| k | decide every | edge w_ir | adversarial time | cooperative success |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['horizon']} | {r['replan_every']} | {r['edge_w_ir']:.2f} ± {r['edge_se']:.2f}"
            f" | {r['adversarial_time']:.0f} ± {r['adversarial_se']:.0f}"
            f" | {r['cooperative_success']:.2f} ± {r['cooperative_se']:.2f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
