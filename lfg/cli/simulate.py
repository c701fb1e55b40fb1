"""`lfg simulate`: synthetic assigned-leader games to a Parquet dataset."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from lfg.errors import LfgError


def add_parser(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate assigned-leader games (or a movement model's tracks) to a Parquet file",
    )
    p.add_argument(
        "--movement",
        default=None,
        help="a movement model with known leaders instead of the game: couzin, "
        "delayed_following, social_force (docs/movement-models.md); --players then sets "
        "its slots per game (default: the model's)",
    )
    p.add_argument("--steps", type=int, default=None, help="movement model: steps per game")
    p.add_argument("--players", type=int, default=None, help="agents per game (>= 1)")
    p.add_argument("--goals", type=int, default=None, help="goals per game (>= 1; games only)")
    p.add_argument("--games", type=int, required=True, help="number of games (>= 1)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--out", required=True, help="output .parquet path")
    p.add_argument(
        "--humans",
        default="default",
        help="human-model preset (default, paper-literal, v1, noisy) or FILE.json: field, "
        "noise, body",
    )
    p.add_argument(
        "--noise",
        default=None,
        help="action noise: none, epsilon, boltzmann (default: the preset's)",
    )
    p.add_argument("--noise-level", type=float, default=0.0, help="epsilon or temperature")
    p.add_argument(
        "--balance",
        choices=("auto", "yes", "no"),
        default="auto",
        help="equal counts of every leader configuration (auto: <= 3 players)",
    )
    p.add_argument("--max-steps", type=int, default=1000, help="time limit (default 1000)")
    p.set_defaults(func=run)


def check_out(path: str, suffix: str) -> Path:
    out = Path(path)
    if out.suffix != suffix:
        raise LfgError("out", f"must end in {suffix}, got {str(out)!r}")
    if out.exists() and out.is_dir():
        raise LfgError("out", f"{out} is a directory")
    return out


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from lfg.data.parquet import write_dataset
    from lfg.data.simulate import simulate_dataset
    from lfg.game.config import GameConfig
    from lfg.humans.noise import NoiseConfig
    from lfg.humans.presets import load_humans

    out = check_out(args.out, ".parquet")
    if args.movement is not None:
        return _run_movement(args, out)
    if args.players is None or args.goals is None:
        raise LfgError("players" if args.players is None else "goals", "is required for games")
    preset = load_humans(args.humans)
    humans = preset.assigned()
    if args.noise is not None:
        humans = replace(humans, noise=NoiseConfig(args.noise, args.noise_level))
    if args.players < 1:
        raise LfgError("players", f"must be >= 1, got {args.players}")
    if args.goals < 1:
        raise LfgError("goals", f"must be >= 1, got {args.goals}")
    config = preset.game(
        GameConfig(n_humans=args.players, n_goals=args.goals, max_steps=args.max_steps)
    )
    balanced = {"auto": None, "yes": True, "no": False}[args.balance]
    t0 = time.perf_counter()
    ds = simulate_dataset(
        args.players,
        args.goals,
        args.games,
        args.seed,
        config=config,
        humans=humans,
        balanced=balanced,
        progress=True,
    )
    sim_s = time.perf_counter() - t0
    write_dataset(ds, out)
    print(
        f"wrote {ds.n_games} games ({int(ds.length.sum())} timesteps, mean length "
        f"{ds.length.mean():.0f}) to {out} in {time.perf_counter() - t0:.1f} s "
        f"(simulation {sim_s:.1f} s)"
    )
    return 0


def _run_movement(args: argparse.Namespace, out: Path) -> int:
    import jax

    from lfg.data.movement import movement_model
    from lfg.data.parquet import write_dataset

    if args.movement == "assigned":
        raise LfgError("movement", "the assigned-leader game is the default: drop --movement")
    if args.goals is not None:
        raise LfgError("goals", f"movement model {args.movement!r} has no goals")
    settings = {}
    if args.players is not None:
        settings["n_agents"] = args.players
    if args.steps is not None:
        settings["n_steps"] = args.steps
    model = movement_model(args.movement, **settings)
    t0 = time.perf_counter()
    ds = model.simulate(jax.random.key(args.seed), args.games)
    sim_s = time.perf_counter() - t0
    write_dataset(ds, out)
    print(
        f"wrote {ds.n_games} {args.movement} games ({int(ds.agent_present.sum())} "
        f"agent-frames, {ds.n_agents} slots) to {out} in {time.perf_counter() - t0:.1f} s "
        f"(simulation {sim_s:.1f} s)"
    )
    return 0
