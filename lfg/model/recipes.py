"""Named training recipes and the experiment runner that produced docs/model.md's numbers.

    python -m lfg.model --players 2 --goals 2 --games 15000 --recipe cpu \\
        --out out/model/sim2p.eqx

simulates assigned-leader games with `lfg.data.simulate.simulate_dataset` (several
`--players` values train one model on all of them), trains with the named recipe and
prints a JSON summary (validation accuracy, wall time, settings).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from lfg.errors import LfgError
from lfg.model.train import TrainConfig, train


def recipe(name: str, **overrides: Any) -> TrainConfig:
    """A named recipe with optional overrides.

    paper: the paper's recipe on whole games (100k steps, batch 250, lr 1e-4, hidden 64).
    paper-tbptt: the same 100k steps, batch, lr and model, trained by truncated BPTT
        over 4-observation chunks: the fast way to run the full-length recipe on a CPU.
    cpu: 2000 steps of batch 64, lr 3e-3 with warm-up and cosine decay, truncated BPTT
        over 4-observation chunks: reaches the paper's accuracy in well under a minute.
    """
    base: dict[str, dict[str, Any]] = {
        "paper": {},
        "paper-tbptt": {"tbptt": 4},
        "cpu": {
            "steps": 2000,
            "batch_size": 64,
            "lr": 3e-3,
            "schedule": "cosine",
            "warmup_steps": 100,
            "tbptt": 4,
            "val_every": 250,
        },
    }
    if name not in base:
        raise LfgError("recipe", f"unknown recipe {name!r}; known: {sorted(base)}")
    return TrainConfig(**{**base[name], **overrides})


RECIPES = ("paper", "paper-tbptt", "cpu")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(
        prog="python -m lfg.model",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    p.add_argument("--players", type=int, nargs="+", default=[2])
    p.add_argument("--goals", type=int, default=2)
    p.add_argument("--games", type=int, default=15000)
    p.add_argument("--sim-seed", type=int, default=0)
    p.add_argument("--recipe", choices=RECIPES, default="cpu")
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--init-from", type=Path, default=None)
    p.add_argument("--out", type=Path, default=Path("out/model/model.eqx"))
    p.add_argument("--no-resume", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    from lfg.data.simulate import simulate_dataset

    t0 = time.perf_counter()
    data = [simulate_dataset(n, a.goals, a.games, a.sim_seed + i) for i, n in enumerate(a.players)]
    sim_s = time.perf_counter() - t0
    over: dict[str, Any] = {"seed": a.seed}
    if a.steps is not None:
        over["steps"] = a.steps
    cfg = recipe(a.recipe, **over)
    res = train(
        data,
        cfg,
        a.out,
        init_from=a.init_from,
        progress=not a.no_progress,
        resume=not a.no_resume,
    )
    last = res.history[-1] if res.history else {}
    summary = {
        "recipe": a.recipe,
        "players": a.players,
        "goals": a.goals,
        "games": a.games,
        "simulate_s": round(sim_s, 1),
        "train_wall_s": round(res.wall_s, 1),
        "steps": res.steps,
        "val_acc": res.val_acc,
        "final_row": last,
        "out": str(res.out_path),
        "simulator": {k: data[0].meta.get(k) for k in ("config", "humans", "package_version")},
        "config": cfg.to_dict(),
    }
    print(json.dumps(summary, indent=1))
    return summary
