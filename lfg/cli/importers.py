"""`lfg import`: bring outside data into lfg's dataset schema."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    p = sub.add_parser("import", help="import outside data (eth-ucy) into a .parquet dataset")
    kinds = p.add_subparsers(dest="kind", required=True, metavar="KIND")
    e = kinds.add_parser("eth-ucy", help="an ETH/UCY pedestrian scene folder (obsmat.txt ...)")
    e.add_argument("scene_dir", help="folder with obsmat.txt, groups.txt, destinations.txt")
    e.add_argument("--out", required=True, help="output .parquet path")
    e.add_argument(
        "--window",
        type=float,
        default=60.0,
        help="cut the scene into games of this many seconds (0: one game)",
    )
    e.add_argument(
        "--goals",
        choices=("destinations", "exits"),
        default="destinations",
        help="goals from destinations.txt or estimated exits",
    )
    e.add_argument("--max-people", type=int, default=None, help="at most this many per game")
    e.set_defaults(func=run_eth_ucy)


def run_eth_ucy(args: argparse.Namespace) -> int:
    from lfg.cli.simulate import check_out
    from lfg.data.eth_ucy import import_eth_ucy
    from lfg.data.parquet import write_dataset

    out = check_out(args.out, ".parquet")
    ds = import_eth_ucy(
        args.scene_dir,
        window=args.window or None,
        goals=args.goals,
        max_people=args.max_people,
    )
    write_dataset(ds, out)
    print(f"wrote {ds.n_games} games, up to {ds.n_agents} people and {ds.n_goals} goals, to {out}")
    return 0
