"""`lfg serve`: the browser game server (FastAPI + uvicorn)."""

from __future__ import annotations

import argparse
import json
import os
import sys

from lfg.cli.choices import POLICIES, TASKS
from lfg.errors import LfgError


def _kv(s: str) -> tuple[str, object]:
    if "=" not in s:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {s!r}")
    k, v = s.split("=", 1)
    try:
        return k, json.loads(v)
    except json.JSONDecodeError:
        return k, v


def add_parser(sub) -> None:
    p = sub.add_parser("serve", help="run the browser game server (studies with people)")
    p.add_argument("--db", default="sqlite:///lfg.sqlite", help="sqlite:///PATH or postgresql://")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--tick-rate", type=float, default=15.0, help="game steps per second")
    p.add_argument("--study", default="default", help="id of the default study")
    p.add_argument("--team-size", type=int, default=2, help="people per game (paper: 2)")
    p.add_argument("--goals", type=int, default=2, help="goals per game")
    p.add_argument("--sim-humans", type=int, default=0, help="simulated humans per game")
    p.add_argument("--sim-model", default="assigned", help="simulated humans: assigned, task")
    p.add_argument(
        "--humans",
        default="default",
        help="human-model preset (default, paper-literal, v1, noisy) or FILE.json for "
        "simulated humans",
    )
    p.add_argument(
        "--robot",
        default=None,
        choices=POLICIES,
        metavar="POLICY",
        help="robot policy, none if unset: %(choices)s",
    )
    p.add_argument(
        "--robot-task",
        default="free",
        choices=TASKS,
        help="the robot's task: free, adversarial, cooperative (g* hidden from people), edge",
    )
    p.add_argument("--max-steps", type=int, default=1000, help="game time limit in steps")
    p.add_argument(
        "--game",
        type=_kv,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="any other GameConfig field, e.g. --game capture_radius=25",
    )
    p.add_argument("--lobby-timeout", type=float, default=120.0, help="seconds to find a team")
    p.add_argument("--countdown", type=float, default=3.0, help="seconds before play")
    p.add_argument("--grace", type=float, default=30.0, help="seconds a disconnected player has")
    p.add_argument(
        "--admin-token",
        default=os.environ.get("LFG_ADMIN_TOKEN", ""),
        help="admin bearer token (default: $LFG_ADMIN_TOKEN, else a new random one)",
    )
    p.add_argument("--join-rate", type=float, default=2.0, help="new participants/s per address")
    p.add_argument("--join-burst", type=int, default=20)
    p.add_argument("--message-rate", type=float, default=40.0, help="messages/s per connection")
    p.add_argument("--replay-data", action="append", default=[], help="Parquet file to replay")
    p.add_argument(
        "--model",
        action="append",
        default=[],
        help="leadership model (2p, 3p or a checkpoint): the first is an LFG robot's "
        "(default 3p); all are offered on the replay page",
    )
    p.add_argument("--log-level", default="warning", help="uvicorn log level")
    p.set_defaults(func=run)


def build_settings(args: argparse.Namespace):
    import secrets

    from lfg.web.settings import Settings, TeamConfig

    team = TeamConfig(
        people=args.team_size,
        sim_humans=args.sim_humans,
        sim_model=args.sim_model,
        humans=args.humans,
        robot=args.robot,
        robot_task=args.robot_task,
        model=args.model[0] if args.model else "3p",
        n_goals=args.goals,
        max_steps=args.max_steps,
        game=dict(args.game),
    )
    return Settings(
        db_url=args.db,
        host=args.host,
        port=args.port,
        tick_rate=args.tick_rate,
        team=team,
        default_study=args.study,
        lobby_timeout_s=args.lobby_timeout,
        countdown_s=args.countdown,
        grace_s=args.grace,
        admin_token=args.admin_token or secrets.token_urlsafe(24),
        joins_per_s=args.join_rate,
        join_burst=args.join_burst,
        messages_per_s=args.message_rate,
        message_burst=max(10, int(2 * args.message_rate)),
        replay_data=tuple(args.replay_data),
        models=tuple(args.model),
    )


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from lfg.web.app import create_app
    from lfg.web.db import Database

    settings = build_settings(args)
    # Open once here so a bad URL, a newer schema or a busy SQLite file is one clear line.
    Database(settings.db_url, exclusive=True).close()
    app = create_app(settings)
    base = f"http://{settings.host}:{settings.port}"
    print(
        f"lfg serve: {base}/ (game)  {base}/admin  {base}/replay\n"
        f"lfg serve: admin token: {settings.admin_token}",
        file=sys.stderr,
        flush=True,
    )
    config = uvicorn.Config(
        app,
        host=settings.host,
        port=settings.port,
        log_level=args.log_level,
        ws_max_size=64 * 1024,
        # Tick messages are ~100 bytes: compressing them costs more CPU than it saves.
        ws_per_message_deflate=False,
        timeout_graceful_shutdown=5,
        proxy_headers=False,
        server_header=False,
    )
    server = uvicorn.Server(config)
    server.run()
    if not server.started:
        raise LfgError("serve", f"could not start on {settings.host}:{settings.port}")
    return 0
