"""The storage layer and a whole game on PostgreSQL (runs when LFG_TEST_POSTGRES_URL is set).

Example: LFG_TEST_POSTGRES_URL=postgresql://lfg:lfg@127.0.0.1/lfg_test (an empty database
this test may fill and empty).
"""

from __future__ import annotations

import asyncio
import os
import time

import pytest
import sqlalchemy as sa

from lfg.web import db as dbm
from lfg.web.bot import play_bot
from lfg.web.export import export_dataset
from lfg.web.settings import TeamConfig

from .conftest import fast_settings, running_server

URL = os.environ.get("LFG_TEST_POSTGRES_URL")
pytestmark = pytest.mark.skipif(not URL, reason="set LFG_TEST_POSTGRES_URL to test PostgreSQL")


@pytest.fixture
def pg_url():
    eng = sa.create_engine(dbm.normalise_url(URL))
    dbm.md.drop_all(eng)
    eng.dispose()
    yield URL
    eng = sa.create_engine(dbm.normalise_url(URL))
    dbm.md.drop_all(eng)
    eng.dispose()


def test_game_and_orphans_on_postgres(pg_url, tmp_path):
    s = fast_settings(tmp_path, db_url=pg_url, team=TeamConfig(people=2, max_steps=20))
    with running_server(s) as base:

        async def two():
            return await asyncio.gather(play_bot(base, seed=1), play_bot(base, seed=2))

        a, b = asyncio.run(two())
    assert a.end["complete"] and b.end["complete"]
    d = dbm.Database(pg_url)
    assert d.schema_version() == dbm.SCHEMA_VERSION
    ds = export_dataset(d, complete_only=True)
    assert ds.n_games == 1 and int(ds.length[0]) == 21
    # A live game of a server not seen for long is recovered; one of a live server is not.
    common = dict(
        study_id="default",
        config={},
        team={},
        kinds=["person", "person"],
        leader=[2, 0],
        leader_index=0,
        seed=2**40,
        agent_pos0=[[1, 1], [2, 2]],
        goal_pos=[[3, 3], [4, 4]],
        tick_rate=20.0,
        task={"kind": "free"},
        seats=[],
    )
    d.register_server("dead", "h")
    d.register_server("alive", "h")
    with d.engine.begin() as c:
        c.execute(dbm.servers_t.update().where(dbm.servers_t.c.id == "dead").values(last_seen=0.0))
    g_dead = d.create_game(server_id="dead", **common)
    g_alive = d.create_game(server_id="alive", **common)
    d.heartbeat("alive")
    assert d.recover_orphans("me", stale_s=15.0) == [g_dead]
    assert d.game(g_dead)["status"] == "incomplete" and d.game(g_alive)["status"] == "countdown"
    assert d.game(g_dead)["seed"] == 2**40
    assert time.time() - d.game(g_dead)["ended_at"] < 60
    d.close()
