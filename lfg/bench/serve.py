"""Load benchmark of the browser-game server: many concurrent games of bot clients.

A real `lfg serve` process (SQLite in a temporary folder, loopback only) runs `games` games
of `people` bot clients each; after every game has started, the server's clock is measured
for `seconds`: how late each tick ran against its schedule (jitter), how many ticks could
not run on time (missed), how long a tick's work took, and how regularly clients got ticks.
"""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from lfg.errors import LfgError


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(
    db_url: str, port: int, token: str, extra: list[str], log_path: Path
) -> subprocess.Popen:
    """`lfg serve` as a child process on 127.0.0.1 (its output goes to `log_path`)."""
    cmd = [sys.executable, "-m", "lfg.cli.main", "serve", "--db", db_url, "--port", str(port)]
    cmd += ["--host", "127.0.0.1", "--admin-token", token, *extra]
    log = open(log_path, "ab")  # noqa: SIM115 - the child owns it until it exits
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)


def wait_healthy(base: str, proc: subprocess.Popen, timeout: float = 90.0) -> None:
    import httpx

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise LfgError("serve", f"the server exited with code {proc.returncode}")
        try:
            if httpx.get(base + "/api/health", timeout=1.0, trust_env=False).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise LfgError("serve", f"the server did not answer within {timeout:.0f} s")


def stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def _pct(x: list[float], q: float) -> float:
    return float(np.percentile(x, q)) if x else 0.0


async def _drive(base: str, token: str, games: int, people: int, seconds: float) -> dict:
    import httpx

    from lfg.web.bot import BotRecord, play_bot

    stop = asyncio.Event()
    recs = [BotRecord() for _ in range(games * people)]
    bots = [
        asyncio.create_task(
            play_bot(base, seed=i, stop=stop, record=recs[i], max_seconds=seconds + 120)
        )
        for i in range(games * people)
    ]
    auth = {"authorization": f"Bearer {token}"}
    async with httpx.AsyncClient(base_url=base, headers=auth, trust_env=False) as http:
        t0 = time.monotonic()
        while sum(r.assigned is not None for r in recs) < len(recs):
            if time.monotonic() - t0 > 60 or any(b.done() for b in bots):
                break
            await asyncio.sleep(0.1)
        await asyncio.sleep(1.0)  # every countdown over: all games are playing
        await http.get("/api/admin/stats", params={"reset": "true"})
        w0 = time.monotonic()
        await asyncio.sleep(seconds)
        w1 = time.monotonic()
        stats = (await http.get("/api/admin/stats")).json()
    stop.set()
    await asyncio.gather(*bots, return_exceptions=True)
    gaps: list[float] = []
    lost = 0
    for r in recs:
        arr = [a for a in r.arrivals if w0 <= a <= w1]
        gaps += np.diff(arr).tolist() if len(arr) > 1 else []
        ts = sorted(r.ticks)
        lost += sum(b - a - 1 for a, b in zip(ts, ts[1:], strict=False) if b - a > 1)
    return {
        "server": stats,
        "client_gap_ms": [g * 1e3 for g in gaps],
        "client_lost_ticks": lost,
        "bots_assigned": sum(r.assigned is not None for r in recs),
        "bots_errors": sum(len(r.errors) for r in recs),
        "games_ended": len({r.assigned["game"] for r in recs if r.end and r.assigned}),
        "window_s": w1 - w0,
    }


def bench_serve(
    games: int = 50,
    seconds: float = 10.0,
    tick_rate: float = 15.0,
    people: int = 2,
    server: tuple[str, str] | None = None,
) -> dict[str, Any]:
    """Run `games` concurrent games of bot clients on loopback; return clock statistics.

    server: (base URL, admin token) of a running server to load instead of starting one
    (its own team size and tick rate then apply; its games must outlast `seconds`).

    Keys: games, people, tick_rate, seconds, ticks, expected_ticks, missed_ticks,
    late_ms_p50/p99/max (server tick lateness = jitter), work_ms_p50/p99 (time a tick's
    steps + database write + sends took), rows_per_s (ticks stored per second),
    client_gap_ms_p50/p99 (time between ticks at a client), client_lost_ticks,
    bots_assigned, bots_errors, games_ended (during the run).
    """
    if games < 1 or people < 1 or seconds <= 0:
        raise LfgError("games", "need games >= 1, people >= 1 and seconds > 0")
    if server is not None:
        base, token = server
        r = asyncio.run(_drive(base, token, games, people, seconds))
        return _summary(r, games, people, tick_rate)
    token = "bench-" + os.urandom(8).hex()
    with tempfile.TemporaryDirectory(prefix="lfg-bench-") as tmp:
        port = free_port()
        base = f"http://127.0.0.1:{port}"
        max_steps = int((seconds + 120) * tick_rate)
        extra = [
            "--tick-rate",
            str(tick_rate),
            "--team-size",
            str(people),
            "--max-steps",
            str(max_steps),
            "--countdown",
            "0.2",
            "--join-rate",
            "10000",
            "--join-burst",
            "100000",
            "--lobby-timeout",
            "300",
        ]
        log_path = Path(tmp) / "server.log"
        proc = start_server(f"sqlite:///{tmp}/bench.sqlite", port, token, extra, log_path)
        try:
            wait_healthy(base, proc)
            r = asyncio.run(_drive(base, token, games, people, seconds))
        finally:
            stop_server(proc)
    return _summary(r, games, people, tick_rate)


def _summary(r: dict, games: int, people: int, tick_rate: float) -> dict[str, Any]:
    s = r["server"]
    window = r["window_s"]
    return {
        "games": games,
        "people": people,
        "tick_rate": tick_rate,
        "seconds": round(window, 3),
        "ticks": s["ticks"],
        "expected_ticks": int(window * tick_rate),
        "missed_ticks": s["missed_ticks"],
        "late_ms_p50": s["late_ms_p50"],
        "late_ms_p99": s["late_ms_p99"],
        "late_ms_max": s["late_ms_max"],
        "work_ms_p50": s["work_ms_p50"],
        "work_ms_p99": s["work_ms_p99"],
        "rows_per_s": s["rows_written"] / window,
        "client_gap_ms_p50": _pct(r["client_gap_ms"], 50),
        "client_gap_ms_p99": _pct(r["client_gap_ms"], 99),
        "client_lost_ticks": r["client_lost_ticks"],
        "bots_assigned": r["bots_assigned"],
        "bots_errors": r["bots_errors"],
        "games_ended": r["games_ended"],
    }


if __name__ == "__main__":
    import json

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    print(json.dumps(bench_serve(games=n, seconds=float(sys.argv[2]) if len(sys.argv) > 2 else 10)))
