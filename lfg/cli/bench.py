"""`lfg bench`: throughput benchmarks (reports, not tests)."""

from __future__ import annotations

import argparse
import json


def _ints(s: str) -> tuple[int, ...]:
    """--batch-sizes: comma-separated integers >= 1 (argparse names the option on error)."""
    try:
        v = tuple(int(x) for x in s.split(","))
    except ValueError:
        v = ()
    if not v or min(v) < 1:
        raise argparse.ArgumentTypeError(f"comma-separated integers >= 1, got {s!r}")
    return v


def _radii(s: str) -> tuple[float, ...]:
    """--body-radius: comma-separated numbers in [0, 50), the game's allowed radii."""
    try:
        v = tuple(float(x) for x in s.split(","))
    except ValueError:
        v = ()
    if not v or min(v) < 0 or max(v) >= 50:
        raise argparse.ArgumentTypeError(f"comma-separated numbers in [0, 50), got {s!r}")
    return v


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks: sim, graph, train, infer, plan, job, serve")
    which = p.add_subparsers(dest="which", required=True, metavar="WHAT")
    s = which.add_parser("sim", help="simulator agent-steps/s (and mpe2 / JaxMARL if installed)")
    s.add_argument("--batch-sizes", type=_ints, default=(1, 64, 1024, 8192))
    s.add_argument("--agents", type=int, default=6)
    s.add_argument("--goals", type=int, default=4)
    s.add_argument("--steps", type=int, default=1000)
    s.add_argument(
        "--body-radius",
        type=_radii,
        default=(None,),
        help="the game's body radius, or several (e.g. 3,0: with bodies, then point agents); "
        "default the game's",
    )
    s.add_argument("--no-others", action="store_true", help="skip mpe2 and JaxMARL")
    s.add_argument("--json", action="store_true", help="print JSON instead of a table")
    s.set_defaults(func=run_sim)
    g = which.add_parser("graph", help="leader-follower graphs/s: greedy, exact, marginals")
    g.add_argument("--batch", type=int, default=100, help="games per batch (default 100)")
    g.add_argument("--agents", type=int, default=6)
    g.add_argument("--goals", type=int, default=4)
    g.add_argument("--repeats", type=int, default=5)
    g.add_argument("--json", action="store_true")
    g.set_defaults(func=run_graph)
    t = which.add_parser("train", help="training steps/s of a recipe (synthetic batches)")
    t.add_argument("--recipe", default="paper", help="paper, paper-tbptt, cpu (default paper)")
    t.add_argument("--agents", type=int, default=2)
    t.add_argument("--goals", type=int, default=2)
    t.add_argument("--steps", type=int, default=10, help="timed steps (default 10)")
    t.add_argument("--json", action="store_true")
    t.set_defaults(func=run_train)

    i = which.add_parser("infer", help="streaming score updates/s for a batch of games")
    i.add_argument("--batch", type=int, default=256, help="games per batch (default 256)")
    i.add_argument("--agents", type=int, default=6)
    i.add_argument("--goals", type=int, default=4)
    i.add_argument("--steps", type=int, default=50, help="timed observations (default 50)")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=run_infer)

    pl = which.add_parser("plan", help="Eq. 2 planner decisions/s for a batch of games")
    pl.add_argument("--batch", type=int, default=100, help="games per batch (default 100)")
    pl.add_argument("--players", type=int, default=6, help="robot included (default 6)")
    pl.add_argument("--goals", type=int, default=4)
    pl.add_argument("--horizon", type=int, default=20, help="k, raw steps ahead (default 20)")
    pl.add_argument("--model", default=None, help="model file or shipped name (default 3p)")
    pl.add_argument("--repeats", type=int, default=10)
    pl.add_argument(
        "--policy",
        default=None,
        help="a model policy by name, e.g. LFG_plan_closest (default: the Eq. 2 planner)",
    )
    pl.add_argument("--kind", default="adversarial", help="adversarial or cooperative")
    pl.add_argument("--json", action="store_true")
    pl.set_defaults(func=run_plan)

    j = which.add_parser(
        "job", help="where one Tables II-IV job's time goes: trace, compile, play per step"
    )
    j.add_argument("--cell", default="adversarial:4:2", help="KIND:N:M (default adversarial:4:2)")
    j.add_argument("--policy", default="LFG_closest_pursuer", help="a policy by name")
    j.add_argument("--games", type=int, default=50, help="games of the cell (default 50)")
    j.add_argument("--steps", type=int, default=1000, help="game step limit (default 1000)")
    j.add_argument("--humans", default="default", help="human-model preset or FILE.json")
    j.add_argument("--json", action="store_true")
    j.set_defaults(func=run_job)

    sv = which.add_parser("serve", help="tick-rate jitter of many bot games on loopback")
    sv.add_argument("--games", type=int, default=50)
    sv.add_argument("--seconds", type=float, default=10.0)
    sv.add_argument("--tick-rate", type=float, default=15.0)
    sv.set_defaults(func=run_serve)


def print_rows(rows: list[dict], as_json: bool) -> None:
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    for r in rows:
        if "skipped" in r:
            print(f"{r['simulator']:<22} skipped: {r['skipped']}")
            continue
        name = r["simulator"]
        if "body_radius" in r:
            name += f" (body {r['body_radius']:g})"
        print(
            f"{name:<22} batch {r['batch']:>6}  agents {r['agents']}  "
            f"{r['agent_steps_per_s'] / 1e6:10.3f} M agent-steps/s"
        )


def run_sim(args: argparse.Namespace) -> int:
    from lfg.bench.sim import bench_sim

    rows = bench_sim(
        include_others=not args.no_others,
        batch_sizes=args.batch_sizes,
        n_agents=args.agents,
        n_goals=args.goals,
        n_steps=args.steps,
        body_radii=args.body_radius,
    )
    print_rows(rows, args.json)
    return 0


def run_graph(args: argparse.Namespace) -> int:
    from lfg.graph.bench import bench_graph

    r = bench_graph(
        batch=args.batch, n_agents=args.agents, n_goals=args.goals, repeats=args.repeats
    )
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(
        f"graphs of {r['n_agents']} agents and {r['n_goals']} goals, batch {r['batch']} "
        f"({r['backend']}):"
    )
    for k in ("greedy", "exact", "marginals"):
        print(f"  {k:<10} {r[k + '_graphs_per_s']:>12,.0f} graphs/s")
    return 0


def _print_dict(r: dict, as_json: bool, headline: str) -> None:
    if as_json:
        print(json.dumps(r, indent=2, default=str))
        return
    print(headline)
    for k, v in r.items():
        print(f"  {k:<22} {v:,.3f}" if isinstance(v, float) else f"  {k:<22} {v}")


def run_train(args: argparse.Namespace) -> int:
    from lfg.model.bench import bench_train
    from lfg.model.recipes import recipe

    r = bench_train(recipe(args.recipe), n_agents=args.agents, n_goals=args.goals, steps=args.steps)
    r = {"recipe": args.recipe, **r}
    _print_dict(r, args.json, f"recipe {args.recipe}: {r['steps_per_s']:.1f} training steps/s")
    return 0


def run_infer(args: argparse.Namespace) -> int:
    from lfg.model.bench import bench_infer

    r = bench_infer(
        batch_games=args.batch, n_agents=args.agents, n_goals=args.goals, steps=args.steps
    )
    _print_dict(r, args.json, f"{r['updates_per_s']:,.0f} streaming game updates/s")
    return 0


def run_plan(args: argparse.Namespace) -> int:
    from lfg.model.checkpoint import load_model
    from lfg.models import resolve_model_path
    from lfg.planning.bench import bench_plan

    model = load_model(resolve_model_path(args.model))
    r = bench_plan(
        model,
        batch_games=args.batch,
        n_players=args.players,
        n_goals=args.goals,
        horizon=args.horizon,
        repeats=args.repeats,
        policy=args.policy,
        kind=args.kind,
    )
    _print_dict(r, args.json, f"{r['decisions_per_s']:,.0f} planner decisions/s")
    return 0


def run_job(args: argparse.Namespace) -> int:
    from lfg.errors import check_int
    from lfg.experiments.profile_job import profile_cell_job
    from lfg.experiments.reproduce import parse_cells
    from lfg.planning.registry import policy_spec

    ((kind, n, m),) = parse_cells((args.cell,))
    policy_spec(args.policy)  # an unknown name fails here, with the allowed ones
    check_int(args.games, "games")
    r = profile_cell_job(
        kind, n, m, args.games, args.policy, max_steps=args.steps, humans=args.humans
    )
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"{r['policy']} on {kind}:{n}:{m}, {r['n_games']} games: {r['wall_s']:.1f} s cold")
    for k in ("trace_s", "lower_s", "compile_s", "play_s"):
        print(f"  {k:<14} {r[k]:8.2f}")
    print(f"  per game step of the batch ({r['steps']} steps), ms:")
    for k, v in r["per_step_ms"].items():
        print(f"    {k:<14} {v:8.3f}")
    print(f"    {'overhead':<14} {r['overhead_ms']:8.3f}")
    return 0


def run_serve(args: argparse.Namespace) -> int:
    from lfg.bench.serve import bench_serve

    r = bench_serve(games=args.games, seconds=args.seconds, tick_rate=args.tick_rate)
    print(json.dumps(r, indent=2, default=float))
    return 0
