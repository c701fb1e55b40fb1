"""`lfg demo` (what `make demo` runs): simulate a batch of games, save data and pictures."""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("demo", help="simulate a batch of games; write dataset, GIF and PNGs")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--players", type=int, default=3)
    p.add_argument("--goals", type=int, default=2)
    p.add_argument("--games", type=int, default=500)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from lfg.data.parquet import write_dataset
    from lfg.data.simulate import simulate_dataset
    from lfg.render import render_game, render_grid

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ds = simulate_dataset(args.players, args.goals, args.games, args.seed, progress=True)
    data = write_dataset(ds, out / "games.parquet")
    captured = (ds.goal_alive[np.arange(ds.n_games), ds.length - 1] == 0).any(axis=1)
    gif = render_game(ds, 0, out / "game0.gif")
    png = render_game(ds, 0, out / "game0.png")
    grid = render_grid(ds, out / "games.png", games=list(range(min(8, ds.n_games))))
    print(
        f"simulated {ds.n_games} games of {args.players} players and {args.goals} goals in "
        f"{time.perf_counter() - t0:.1f} s; {captured.mean():.0%} ended in a capture, mean "
        f"length {ds.length.mean():.0f} steps"
    )
    for what, path in (
        ("dataset", data),
        ("animation", gif),
        ("final frame", png),
        ("contact sheet", grid),
    ):
        print(f"  {what:<14} {path}")
    return 0
