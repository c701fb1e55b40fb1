"""`lfg fit humans`: fit the simulated humans' following and social pull to real people."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lfg.errors import LfgError


def add_parser(sub) -> None:
    p = sub.add_parser("fit", help="fit parts of the human model to real pedestrians")
    which = p.add_subparsers(dest="which", required=True, metavar="WHAT")
    h = which.add_parser("humans", help="follow onset and social pull from ETH/UCY scenes")
    h.add_argument(
        "--eth-ucy",
        default=None,
        help="folder of scene folders (default: the scenes shipped with lfg)",
    )
    h.add_argument("--out", default=None, help="write the fitted fields as a --humans FILE.json")
    h.add_argument("--report", default=None, help="write every fitted number as JSON here")
    h.add_argument("--sim-games", type=int, default=200, help="simulated games per weight")
    h.add_argument("--seed", type=int, default=0)
    h.add_argument("--json", action="store_true", help="print every number as JSON")
    h.set_defaults(func=run_humans)


def run_humans(args: argparse.Namespace) -> int:
    from lfg.data.scenes import scenes_dir
    from lfg.experiments.fit_humans import fit_humans
    from lfg.fileio import atomic_write

    if args.sim_games < 1:
        raise LfgError("sim_games", f"must be >= 1, got {args.sim_games}")
    for name in ("out", "report"):
        path = getattr(args, name)
        if path is not None and Path(path).suffix != ".json":
            raise LfgError(name, f"must end in .json, got {path!r}")
    root = Path(args.eth_ucy) if args.eth_ucy else scenes_dir()
    res = fit_humans(root, sim_games=args.sim_games, seed=args.seed, progress=not args.json)
    if args.out:
        atomic_write(args.out, lambda p: p.write_text(json.dumps(res["preset"], indent=1) + "\n"))
    if args.report:
        text = json.dumps(res, indent=1, default=float) + "\n"
        atomic_write(args.report, lambda p: p.write_text(text))
    if args.json:
        print(json.dumps(res, indent=1, default=float))
        return 0
    on = res["onset"]["all"]
    print(
        f"follow onset (all scenes): range {on['range_m']:.2f} m = "
        f"{res['preset']['follow_rule']['range']} units, align_cos {on['align_cos']}"
    )
    for r in res["onset"]["loso"]:
        print(
            f"  held out {r['held_out']}: range {r['range_m']} m, align {r['align_cos']}; "
            f"log-lik/pair {r['loglik_per_pair']:.3f} (base rate {r['base_loglik_per_pair']:.3f})"
            f", precision {r['precision']:.2f}, recall {r['recall']:.2f}"
        )
    so = res["social"]
    print(
        f"social pull: real beta {so['real_pooled']['beta']:+.4f} +- {so['real_pooled']['se']:.4f}"
        f"; simulated beta at weights {so['weights']}: "
        + ", ".join(f"{s['beta']:+.3f}" for s in so["sim"])
        + f" -> weight {so['weight']:g}"
        + (" (a bound: every weight over-predicts)" if so["bound_only"] else "")
    )
    for r in so["loso"]:
        print(
            f"  held out {r['held_out']}: weight {r['weight']:g}, simulated beta "
            f"{r['sim_beta_at_weight']:+.3f} vs held-out {r['held_out_beta']:+.3f} "
            f"(se {r['held_out_se']:.3f})"
        )
    for k, e in res["exits"].items():
        print(
            f"same exit, {k}: walking together {e['together']:.2f} ({e['n_together']} pairs), "
            f"strangers from the same side {e['strangers']:.2f} ({e['n_strangers']} pairs)"
        )
    if args.out:
        print(f"wrote {args.out} (use it with --humans {args.out})")
    return 0
