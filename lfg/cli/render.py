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
    p.add_argument(
        "--graph", default=None, help="draw leader arrows from an `lfg infer` .parquet file"
    )
    p.add_argument(
        "--view",
        choices=("agents", "canvas"),
        default="agents",
        help="agents: zoom to the box around the agents (default); canvas: the whole plane",
    )
    p.add_argument("--scores", action="store_true", help="print each arrow's score")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lfg.data.parquet import read_dataset
    from lfg.render import graph_edges, render_game
    from lfg.render.game import _check_game

    ds = read_dataset(args.dataset)
    edges_fn = None
    if args.graph is not None:
        edges_fn = graph_edges(args.graph, ds, _check_game(ds, args.game))
    out = render_game(
        ds,
        args.game,
        args.out,
        fps=args.fps,
        stride=args.stride,
        edges_fn=edges_fn,
        view=args.view,
        edge_scores=args.scores,
    )
    print(f"wrote {out}")
    return 0
