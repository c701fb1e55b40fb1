"""`lfg reproduce`: the whole paper, one command."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="run every experiment of the paper; write a report")
    p.add_argument("--out", default="out/reproduce", help="output folder")
    p.add_argument(
        "--quick",
        action="store_true",
        help="shipped models and small samples (about 3 minutes on 2 cores)",
    )
    p.add_argument(
        "--use-shipped-model",
        action="store_true",
        help="skip training; use the models inside the package",
    )
    p.add_argument("--recipe", default="cpu", help="training recipe: cpu, paper, paper-tbptt")
    p.add_argument("--backend", default="local", help="local or ray")
    p.add_argument("--ray-address", default=None, help="Ray cluster to join (default: local)")
    p.add_argument("--horizon", type=int, default=20, help="planner look-ahead k (raw steps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--eth-ucy", default=None, help="folder of ETH/UCY scenes")
    p.add_argument(
        "--only",
        default=None,
        help="comma-separated sections: training,table1,real,fig7,tables,animations",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lfg.errors import LfgError
    from lfg.experiments.reproduce import SECTIONS, ReproduceConfig, reproduce

    if args.horizon < 1:
        raise LfgError("horizon", f"k must be >= 1, got {args.horizon}")
    only = tuple(args.only.split(",")) if args.only else SECTIONS
    cfg = ReproduceConfig(
        out=Path(args.out),
        quick=args.quick,
        use_shipped_model=args.use_shipped_model,
        recipe=args.recipe,
        backend=args.backend,
        ray_address=args.ray_address,
        horizon=args.horizon,
        seed=args.seed,
        eth_ucy=Path(args.eth_ucy) if args.eth_ucy else None,
    )
    res = reproduce(cfg, only)
    print(
        f"report: {Path(args.out) / 'report.md'} (and report.html, results.json); "
        f"total {res['wall_s']:.0f} s"
    )
    return 0
