"""`lfg export`: recorded browser games to the Parquet schema of synthetic data."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="export recorded browser games to a Parquet dataset")
    p.add_argument("--db", required=True, help="sqlite:///PATH or postgresql://...")
    p.add_argument("--out", required=True, help="output .parquet path")
    p.add_argument("--study", default=None, help="only this study's games")
    p.add_argument("--complete-only", action="store_true", help="skip games that ended early")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lfg.web.export import export_parquet

    ds = export_parquet(args.db, args.out, args.study, args.complete_only)
    statuses: dict[str, int] = {}
    for g in ds.meta["games"]:
        statuses[g["status"]] = statuses.get(g["status"], 0) + 1
    print(
        f"wrote {ds.n_games} games ({int(ds.length.sum())} timesteps; "
        + ", ".join(f"{n} {s}" for s, n in sorted(statuses.items()))
        + f") to {args.out}"
    )
    return 0
