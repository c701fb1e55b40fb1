"""`lfg evaluate graph|real|ceiling|runs`: leader-follower graph accuracy (Table I), real
scenes, how far any robot can move a task's outcome, and two reproductions compared."""

from __future__ import annotations

import argparse
import json


def add_parser(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate the leader-follower graph")
    which = p.add_subparsers(dest="which", required=True, metavar="WHAT")
    g = which.add_parser("graph", help="accuracy of G* against ground-truth leaders")
    g.add_argument(
        "dataset",
        nargs="?",
        default=None,
        help="a .parquet dataset with leaders (default: simulate games)",
    )
    g.add_argument("--model", default=None, help="model file, or shipped 2p / 3p (default 3p)")
    g.add_argument("--players", type=int, default=3, help="players when simulating")
    g.add_argument("--goals", type=int, default=2, help="goals when simulating")
    g.add_argument("--games", type=int, default=200, help="games when simulating")
    g.add_argument("--seed", type=int, default=1)
    g.add_argument(
        "--humans",
        default="default",
        help="human-model preset or FILE.json of the simulated games (default: default)",
    )
    g.add_argument("--method", default="greedy", help="greedy or exact")
    g.add_argument("--stride", type=int, default=5, help="evaluate every k-th timestep")
    g.add_argument(
        "--initiator-confidence",
        type=float,
        default=None,
        help="data without goals: agents the model is less sure of than this (0..1) lead "
        "themselves, as in `lfg infer` (default: lfg.graph.initiators, 0.95)",
    )
    g.add_argument("--json", action="store_true")
    g.set_defaults(func=run_graph)
    r = which.add_parser("real", help="group coherence and goal inference on real people")
    r.add_argument("dataset", help="a .parquet dataset from `lfg import eth-ucy`")
    r.add_argument("--model", default=None, help="model file, or shipped 2p / 3p (default 3p)")
    r.add_argument("--method", default="greedy", help="greedy or exact")
    r.add_argument("--stride", type=int, default=5)
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=run_real)
    c = which.add_parser(
        "ceiling",
        help="hindsight best and worst over a library of robots on the same games",
        description="Plays a library of robots (the model-free policies of the task, "
        "lead-macro variants, random-waypoint wanderers) on the same games of each cell and "
        "reports each robot's mean beside the per-game hindsight best and worst.",
    )
    c.add_argument("--cells", nargs="+", default=["adversarial:4:2", "cooperative:4:3"])
    c.add_argument("--games", type=int, default=90, help="games a cell (default 90)")
    c.add_argument("--seed", type=int, default=0, help="base seed (0: the reproduction's)")
    c.add_argument("--wanderers", type=int, default=20, help="random-waypoint robots")
    c.add_argument(
        "--no-lead-variants",
        action="store_true",
        help="leave out lead_from_ahead at other lead-macro settings",
    )
    c.add_argument(
        "--rows", default="", help="more policies by name, comma-separated (LFG rows use --model)"
    )
    c.add_argument("--model", default=None, help="model file, or shipped 2p / 3p (default 3p)")
    c.add_argument("--humans", default="default", help="human-model preset or FILE.json")
    c.add_argument("--out", default=None, help="write the results as JSON here")
    c.add_argument("--plot", default=None, help="write a PNG of the results here")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=run_ceiling)
    rr = which.add_parser(
        "runs",
        help="two reproductions' Tables II-IV side by side",
        description="For each table cell and policy both runs have: the old mean with its "
        "95%% interval and the new mean, and whether the new mean lies inside.",
    )
    rr.add_argument("old", help="results.json of the earlier run (or its --out folder)")
    rr.add_argument("new", help="results.json of the later run (or its --out folder)")
    rr.add_argument("--json", action="store_true")
    rr.set_defaults(func=run_runs)
    tr = which.add_parser(
        "transfer",
        help="leave one movement model out: train on the others, score the held-out one",
        description="For each movement model (docs/movement-models.md): train a general "
        "model on the others, fit its initiator threshold on their games, and score it "
        "beside heading, directional correlation, mFLICA, nearest and front-of-group on "
        "the held-out model's games.",
    )
    tr.add_argument("--out", required=True, help="folder for the models, transfer.json and .md")
    tr.add_argument(
        "--models",
        default=None,
        help="comma-separated movement models (default: assigned, couzin, "
        "delayed_following, social_force)",
    )
    tr.add_argument(
        "--held-out", default=None, help="comma-separated folds to run (default: every model)"
    )
    tr.add_argument("--steps", type=int, default=None, help="training steps per fold")
    tr.add_argument("--batch-size", type=int, default=None, help="training batch (default 64)")
    tr.add_argument("--train-games", type=int, default=None, help="games per training model")
    tr.add_argument("--test-games", type=int, default=None, help="games of the held-out model")
    tr.add_argument("--fit-games", type=int, default=None, help="games per model to fit on")
    tr.add_argument("--agents", type=int, default=None, help="slots per game (every model)")
    tr.add_argument("--game-steps", type=int, default=None, help="steps per game (every model)")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--json", action="store_true")
    tr.set_defaults(func=run_transfer)


# The baselines of `lfg.graph.baselines.baseline_scorers` run beside the model.
_BASELINES = ("heading", "directional_correlation", "mflica", "front")


def _scorers(model_spec: str | None, min_confidence: float | None = None) -> dict:
    """The model (with the initiator rule of `lfg infer` on data without goals) and the
    baselines."""
    from lfg.errors import LfgError
    from lfg.graph.baselines import baseline_scorers
    from lfg.graph.initiators import INITIATOR_MIN_CONFIDENCE, drop_unsure_leaders_numpy
    from lfg.model.checkpoint import load_model
    from lfg.models import resolve_model_path

    conf = INITIATOR_MIN_CONFIDENCE if min_confidence is None else min_confidence
    if not 0.0 <= conf <= 1.0:
        raise LfgError("initiator-confidence", f"must be in [0, 1], got {conf}")
    model = load_model(resolve_model_path(model_spec))

    def scores(ds):
        return drop_unsure_leaders_numpy(model.scores(ds), conf)

    base = baseline_scorers()
    return {"model": scores, **{k: base[k] for k in _BASELINES}}


def _num(v) -> str:
    return "—" if v is None else f"{v:.3f}"


def run_graph(args: argparse.Namespace) -> int:
    from lfg.experiments.evaluate import evaluate_graph

    scorers = _scorers(args.model, args.initiator_confidence)
    if args.dataset:
        from lfg.data.parquet import read_dataset

        ds = read_dataset(args.dataset)
    else:
        from lfg.data.simulate import simulate_dataset
        from lfg.game.config import GameConfig
        from lfg.humans.presets import load_humans

        preset = load_humans(args.humans)
        config = preset.game(GameConfig(n_humans=args.players, n_goals=args.goals))
        ds = simulate_dataset(
            args.players, args.goals, args.games, args.seed, config=config, humans=preset.assigned()
        )
    from lfg.graph.mflica import mflica_factions

    res = evaluate_graph(
        ds,
        scorers,
        method=args.method,
        stride=args.stride,
        faction_scorers={"mflica_factions": mflica_factions},
    )
    if args.json:
        print(json.dumps(res, indent=1, default=float))
        return 0
    print(
        f"G* accuracy ({args.method}, {res['n_examples']} agent-timesteps, mean over "
        f"{res['n_configurations']} leader configurations):"
    )
    print(f"  {'model':<24} {_num(res['accuracy'])}")
    print(f"  {'random':<24} {_num(res['random_accuracy'])}")
    for k, v in res["baselines"].items():
        print(f"  {k:<24} {_num(v)}")
    print(
        "factions (example means; mflica_factions: mFLICA's own factions):\n"
        f"  {'':<24} {'root acc':>8} {'init P':>7} {'init R':>7} {'init F':>7}"
    )
    for k, f in res["factions"].items():
        print(
            f"  {k:<24} {_num(f['root_accuracy']):>8} {_num(f['initiator_precision']):>7} "
            f"{_num(f['initiator_recall']):>7} {_num(f['initiator_f_score']):>7}"
        )
    return 0


def run_real(args: argparse.Namespace) -> int:
    from lfg.data.parquet import read_dataset
    from lfg.experiments.evaluate import evaluate_real

    res = evaluate_real(
        read_dataset(args.dataset), _scorers(args.model), method=args.method, stride=args.stride
    )
    if args.json:
        print(json.dumps(res, indent=1, default=float))
        return 0
    for key in ("group_coherence", "goal_accuracy"):
        r = res[key]
        base = ", ".join(f"{k} {_num(v)}" for k, v in r["baselines"].items())
        print(f"{key}: model {_num(r['model'])}, chance {_num(r['chance'])}; {base}")
    return 0


def run_ceiling(args: argparse.Namespace) -> int:
    from lfg.errors import check_int
    from lfg.experiments.ceiling import (
        format_ceiling,
        influence_ceiling,
        plot_ceiling,
        robot_library,
    )
    from lfg.experiments.reproduce import parse_cells
    from lfg.experiments.tasks import CellSpec
    from lfg.humans.presets import load_humans

    check_int(args.games, "games")
    cells = parse_cells(tuple(args.cells))
    preset = load_humans(args.humans)
    rows = tuple(r for r in args.rows.split(",") if r)
    model = None
    if rows:
        from lfg.model.checkpoint import load_model
        from lfg.models import resolve_model_path
        from lfg.planning.registry import policy_spec

        for r in rows:
            policy_spec(r)  # an unknown name fails before any game is played
        model = load_model(resolve_model_path(args.model))
    results = []
    for kind, n, m in cells:
        lib = robot_library(kind, args.wanderers, not args.no_lead_variants, rows=rows, model=model)
        cell = CellSpec(kind, n, m, args.games, args.seed + 100 * n + m)
        results.append(influence_ceiling(cell, lib, humans=preset, progress=not args.json))
    if args.out:
        from lfg.fileio import atomic_write

        text = json.dumps(results, indent=1)
        atomic_write(args.out, lambda p: p.write_text(text))
    if args.plot:
        plot_ceiling(results, args.plot)
    if args.json:
        print(json.dumps(results))
    else:
        print("\n\n".join(format_ceiling(r) for r in results))
    return 0


def run_runs(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from lfg.experiments.compare_runs import compare_tables, format_changes, load_results

    changes = compare_tables(load_results(args.old), load_results(args.new))
    if args.json:
        print(json.dumps([asdict(c) | {"inside": c.inside} for c in changes]))
    else:
        print(format_changes(changes))
    return 0


def run_transfer(args: argparse.Namespace) -> int:
    from lfg.experiments.movement_transfer import (
        MovementTransferSettings,
        format_table,
        leave_one_model_out,
        write_results,
    )

    over = {
        k: v
        for k, v in {
            "steps": args.steps,
            "batch_size": args.batch_size,
            "train_games": args.train_games,
            "test_games": args.test_games,
            "fit_games": args.fit_games,
            "n_agents": args.agents,
            "n_steps": args.game_steps,
        }.items()
        if v is not None
    }
    for name in ("models", "held_out"):
        given = getattr(args, name)
        if given is not None:
            over[name] = tuple(m.strip() for m in given.split(",") if m.strip())
    if args.test_games is not None:
        over["blocks"] = min(5, args.test_games)
    settings = MovementTransferSettings(seed=args.seed, **over)
    res = leave_one_model_out(settings, args.out)
    js, md = write_results(res, args.out)
    print(js.read_text() if args.json else format_table(res) + f"(also in {md} and {js})")
    return 0
