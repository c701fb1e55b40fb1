"""SIGKILL the server in the middle of several games: nothing acknowledged is lost."""

from __future__ import annotations

import asyncio
import sqlite3

import numpy as np
import pytest

from lfg.bench.serve import free_port, start_server, stop_server, wait_healthy
from lfg.errors import LfgError
from lfg.web.bot import BotRecord, play_bot
from lfg.web.db import Database
from lfg.web.export import export_dataset, export_parquet

from .conftest import ADMIN

ARGS = ["--tick-rate", "20", "--max-steps", "5000", "--countdown", "0.2", "--join-rate", "1000"]


async def _play_until_killed(base: str, proc, n_games: int) -> list[BotRecord]:
    recs = [BotRecord() for _ in range(2 * n_games)]
    bots = [
        asyncio.create_task(play_bot(base, seed=i, record=recs[i], max_seconds=60))
        for i in range(len(recs))
    ]
    # Kill once every bot has seen some ticks, while they keep playing.
    for _ in range(1200):  # up to 60 s: the first game waits for its compilation
        if all(len(r.ticks) >= 15 for r in recs):
            break
        await asyncio.sleep(0.05)
    proc.kill()
    proc.wait(10)
    await asyncio.gather(*bots, return_exceptions=True)
    return recs


def test_sigkill_mid_game_loses_no_acknowledged_tick(tmp_path):
    url = f"sqlite:///{tmp_path}/kill.sqlite"
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    proc = start_server(url, port, ADMIN, ARGS, tmp_path / "server.log")
    try:
        wait_healthy(base, proc)
        recs = asyncio.run(_play_until_killed(base, proc, n_games=3))
    finally:
        stop_server(proc)
    assert all(r.assigned is not None and len(r.ticks) >= 15 for r in recs)
    assert all(r.end is None for r in recs)  # killed mid-game

    con = sqlite3.connect(tmp_path / "kill.sqlite")
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    con.close()

    # Restart on the same database: the interrupted games are marked, not dropped.
    proc = start_server(url, port, ADMIN, ARGS, tmp_path / "server2.log")
    try:
        wait_healthy(base, proc)
        again = asyncio.run(play_bot(base, token=recs[0].token, max_seconds=10))
    finally:
        stop_server(proc)
    assert again.end is not None and again.end["reason"] == "finished" and again.end["code"]

    db = Database(url, create=False)
    games = {g["id"]: g for g in db.games()}
    assert len(games) == 3
    assert {g["status"] for g in games.values()} == {"incomplete"}
    assert {g["end_reason"] for g in games.values()} == {"server_died"}
    for r in recs:
        gid = r.assigned["game"]
        ticks = db.ticks(gid)
        assert [x["t"] for x in ticks] == list(range(len(ticks)))  # no hole in the log
        # Every tick a client saw (state index t = tick t - 1) is stored, identical.
        assert max(r.ticks) <= len(ticks)
        for t, pos in r.ticks.items():
            np.testing.assert_array_equal(
                np.asarray(ticks[t - 1]["pos"], np.float32), np.asarray(pos, np.float32)
            )
    ds = export_dataset(db)
    assert ds.n_games == 3 and {g["status"] for g in ds.meta["games"]} == {"incomplete"}
    with pytest.raises(LfgError, match="no complete games"):
        export_dataset(db, complete_only=True)
    db.close()
    out = export_parquet(url, tmp_path / "after_kill.parquet")
    assert (out.length >= 16).all()
