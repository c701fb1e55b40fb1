"""`lfg train`: fit a pairwise leadership model on one or more datasets."""

from __future__ import annotations

import argparse
import json


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train the pairwise leadership-score model")
    p.add_argument("--data", nargs="+", required=True, help="one or more .parquet datasets")
    p.add_argument("--out", required=True, help="model checkpoint to write (.eqx)")
    p.add_argument(
        "--recipe",
        default="paper",
        help="defaults to start from: paper (Sec. III-A), paper-tbptt, cpu",
    )
    p.add_argument("--steps", type=int, default=None, help="paper: 100000")
    p.add_argument("--batch", type=int, default=None, help="paper: 250")
    p.add_argument("--lr", type=float, default=None, help="paper: 1e-4")
    p.add_argument("--hidden", type=int, default=None, help="paper: 64")
    p.add_argument("--downsample", type=int, default=None, help="raw steps per observation")
    p.add_argument("--features", default=None, help="comma-separated feature names")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--init-from", default=None, help="fine-tune from this model")
    p.add_argument(
        "--no-resume",
        action="store_true",
        help="start afresh even if --out holds a checkpoint of this run",
    )
    p.add_argument(
        "--ship",
        default=None,
        help="also write a weights-only copy (no optimiser state) here, for distribution",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lfg.data.parquet import read_dataset
    from lfg.model.recipes import recipe
    from lfg.model.train import train

    over = {
        k: v
        for k, v in {
            "steps": args.steps,
            "batch_size": args.batch,
            "lr": args.lr,
            "hidden": args.hidden,
            "downsample": args.downsample,
            "seed": args.seed,
        }.items()
        if v is not None
    }
    if args.features:
        over["features"] = tuple(f.strip() for f in args.features.split(","))
    cfg = recipe(args.recipe, **over)  # validates every setting before any data is read
    data = [read_dataset(p) for p in args.data]
    res = train(
        data, cfg, args.out, init_from=args.init_from, progress=True, resume=not args.no_resume
    )
    summary = {"out": str(res.out_path)}
    if args.ship:
        from lfg.model.checkpoint import save_model

        info = {"kind": "model", "val_acc": res.val_acc, "steps": res.steps}
        summary["ship"] = str(save_model(args.ship, res.model, info))
    summary |= {
        "csv": str(res.csv_path),
        "plot": str(res.png_path),
        "steps": res.steps,
        "val_acc": res.val_acc,
        "wall_s": round(res.wall_s, 1),
    }
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(
            f"validation accuracy {res.val_acc:.3f} after {res.steps} steps "
            f"({res.wall_s:.0f} s); model {res.out_path}, log {res.csv_path}, "
            f"plot {res.png_path}"
        )
    return 0
