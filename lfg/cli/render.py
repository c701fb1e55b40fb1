"""`lfg render`: draw a recorded game as an animated GIF or a PNG."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="render one game of a dataset to .gif or .png")
    p.add_argument("dataset", help="a .parquet dataset")
    p.add_argument("--game", type=int, default=0, help="game index in the file (default 0)")
    p.add_argument("--out", required=True, help="output .gif (animation) or .png (final frame)")
    p.add_argument("--fps", type=float, default=30, help="GIF frames per second")
    p.add_argument("--stride", type=int, default=None, help="GIF: draw every k-th step")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lfg.data.parquet import read_dataset
    from lfg.render import render_game

    ds = read_dataset(args.dataset)
    out = render_game(ds, args.game, args.out, fps=args.fps, stride=args.stride)
    print(f"wrote {out}")
    return 0
