"""`lfg reproduce`: the whole paper, one command."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub) -> None:
    from lfg.experiments.reproduce import EXTRA_ROWS  # no JAX: cheap at parse time

    p = sub.add_parser("reproduce", help="run every experiment of the paper; write a report")
    p.add_argument("--out", default="out/reproduce", help="output folder")
    p.add_argument(
        "--quick",
        action="store_true",
        help="shipped models and small samples (about 4 minutes on 2 cores)",
    )
    p.add_argument(
        "--use-shipped-model",
        action="store_true",
        help="skip training; use the models inside the package",
    )
    p.add_argument("--recipe", default="cpu", help="training recipe: cpu, paper, paper-tbptt")
    p.add_argument(
        "--backend",
        default="auto",
        help="auto (process when there are 2+ cores, else local), local, process or ray",
    )
    p.add_argument("--ray-address", default=None, help="Ray cluster to join (default: local)")
    p.add_argument("--horizon", type=int, default=20, help="planner look-ahead k (raw steps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--eth-ucy", default=None, help="folder of ETH/UCY scenes")
    p.add_argument(
        "--humans",
        default="default",
        help="human-model preset (default, paper-literal, v1, noisy) or FILE.json",
    )
    p.add_argument(
        "--cells",
        default=None,
        help="play only these table cells, e.g. adversarial:4:2,cooperative:4:3 "
        "(implies --only tables unless --only is given)",
    )
    p.add_argument("--games", type=int, default=None, help="games per table cell")
    p.add_argument(
        "--compile-cache",
        default="default",
        help="folder of the persistent XLA compilation cache, or 'off' "
        "(default: $LFG_COMPILE_CACHE or ~/.cache/lfg/xla)",
    )
    p.add_argument(
        "--xla-opt-level",
        default="1",
        help="XLA's backend optimisation level for the run's workers, 0-3, or 'keep' "
        "(leave XLA_FLAGS as it is); 1 (default) compiles faster than XLA's 2, same numbers",
    )
    p.add_argument(
        "--extra-rows",
        default=None,
        help="comma-separated robot policies of ours played beside the paper's rows, each in "
        f"the tasks it is registered for, or 'none' (default: {','.join(EXTRA_ROWS)})",
    )
    p.add_argument(
        "--only",
        default=None,
        help="comma-separated sections: training,table1,real,fig7,tables,ablations,claims,"
        "sensitivity,transfer,animations (default: all but sensitivity and transfer)",
    )
    p.set_defaults(func=run)


def _opt_level(value: str) -> int | None:
    from lfg.errors import LfgError
    from lfg.experiments.compile_cache import OPT_LEVELS

    if value == "keep":
        return None
    if value not in {str(level) for level in OPT_LEVELS}:
        allowed = ", ".join(str(level) for level in OPT_LEVELS)
        raise LfgError("xla_opt_level", f"must be {allowed} or 'keep', got {value!r}")
    return int(value)


def run(args: argparse.Namespace) -> int:
    from lfg.errors import LfgError
    from lfg.experiments.reproduce import DEFAULT_SECTIONS, ReproduceConfig, reproduce

    if args.horizon < 1:
        raise LfgError("horizon", f"k must be >= 1, got {args.horizon}")
    cells = tuple(c for c in args.cells.split(",") if c) if args.cells else None
    if args.only:
        only = tuple(args.only.split(","))
    else:
        only = ("tables",) if cells else DEFAULT_SECTIONS
    extra = {}
    if args.extra_rows is not None:
        names = () if args.extra_rows == "none" else args.extra_rows.split(",")
        extra["extra_rows"] = tuple(n for n in names if n)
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
        humans=args.humans,
        cells=cells,
        games=args.games,
        compile_cache=None if args.compile_cache == "off" else args.compile_cache,
        xla_opt_level=_opt_level(args.xla_opt_level),
        **extra,
    )
    res = reproduce(cfg, only)
    print(
        f"report: {Path(args.out) / 'report.md'} (and report.html, results.json); "
        f"total {res['wall_s']:.0f} s"
    )
    return 0
