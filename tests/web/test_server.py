"""Whole games against a real (in-process) server: play, export round trip, reconnects."""

from __future__ import annotations

import asyncio
import json
import re

import httpx
import numpy as np
import pytest
from websockets.asyncio.client import connect

from lfg.data.parquet import read_dataset, write_dataset
from lfg.data.simulate import simulate_dataset
from lfg.game import GameConfig
from lfg.game.bodies import contact_distance
from lfg.web.bot import join, play_bot
from lfg.web.db import Database
from lfg.web.export import export_dataset
from lfg.web.settings import TeamConfig

from .conftest import admin_client, fast_settings, run, running_server


def _keys_right_then_up(n: int) -> list[str]:
    return ["right"] if n < 12 else ["up"]


def _keys_left(n: int) -> list[str]:
    return ["left"] if n % 10 < 7 else []


async def _two_players(base: str):
    a = asyncio.create_task(play_bot(base, keys=_keys_right_then_up, max_seconds=30))
    b = asyncio.create_task(play_bot(base, keys=_keys_left, max_seconds=30))
    return await asyncio.gather(a, b)


def test_game_export_round_trip(server, tmp_path):
    base, settings = server
    ra, rb = run(_two_players(base))
    for r in (ra, rb):
        assert r.errors == [] and r.end is not None, r.errors
        assert r.end["complete"] and r.end["reason"] == "time_limit"
        assert len(r.end["code"]) == 10
    assert ra.assigned["game"] == rb.assigned["game"]
    assert {ra.assigned["you"], rb.assigned["you"]} == {0, 1}
    n = settings.team.max_steps
    assert sorted(ra.ticks) == list(range(1, n + 1)) == sorted(rb.ticks)

    db = Database(settings.db_url, create=False)
    ds = export_dataset(db)
    db.close()
    path = write_dataset(ds, tmp_path / "human.parquet")
    back = read_dataset(path)
    assert back.n_games == 1 and back.n_agents == 2 and int(back.length[0]) == n + 1
    assert back.meta["source"] == "browser" and back.meta["study"] is None
    assert back.meta["games"][0]["status"] == "complete"
    # Positions: exactly what the players were shown, tick by tick.
    np.testing.assert_array_equal(back.agent_pos[0, 0], np.asarray(ra.assigned["pos"], np.float32))
    for t, pos in ra.ticks.items():
        np.testing.assert_array_equal(back.agent_pos[0, t], np.asarray(pos, np.float32))
    # Ground truth = the assigned leader, constant; last record has no action.
    assert (back.leader[0] == back.leader[0, 0]).all()
    assert back.leader[0, 0, ra.assigned["you"]] == ra.assigned["leader"]
    assert back.leader[0, 0, rb.assigned["you"]] == rb.assigned["leader"]
    assert (back.action[0, n] == -1).all()
    # Actions: the key-derived action; each step moved the agent by that action.
    # The two players may meet (their start is random): a move into the other's body is
    # not made (`lfg.game.bodies`), so near the other a step is the action's or none.
    dx = {0: (0, 0), 1: (0, 1), 2: (0, -1), 3: (-1, 0), 4: (1, 0)}
    pos = back.agent_pos[0]
    near = (
        np.linalg.norm(pos[:-1, 0] - pos[:-1, 1], axis=1)
        < contact_distance(settings.team.game_config()) + 2.5
    )
    for slot in (0, 1):
        acts = back.action[0, :n, slot]
        step = np.diff(pos[:, slot], axis=0)
        expect = np.array([dx[int(a)] for a in acts], np.float32)
        inside = (pos[1:, slot] > 0).all(1) & (pos[1:, slot] < 500).all(1)
        free = inside & ~near
        np.testing.assert_allclose(step[free], expect[free], atol=1e-4)
        made = np.abs(step - expect).max(1) <= 1e-4
        stayed = np.abs(step).max(1) <= 1e-4
        assert (made | stayed)[inside].all()
    a_slot = ra.assigned["you"]
    acts_a = back.action[0, :n, a_slot]
    assert (acts_a == 4).sum() >= 5 and (acts_a == 1).sum() >= 5  # right, then up
    assert set(back.action[0, :n, rb.assigned["you"]].tolist()) <= {0, 3}


def test_keys_are_logged_with_their_sequence_numbers(server):
    base, settings = server
    ra, rb = run(_two_players(base))
    db = Database(settings.db_url, create=False)
    game = db.games()[0]
    ticks = db.ticks(game["id"])
    db.close()
    a = ra.assigned["you"]
    sent = dict(ra.keys_sent)
    bits = {"up": 1, "down": 2, "left": 4, "right": 8}
    for r in ticks:
        b, seq = r["keys"][a]
        if seq >= 0:
            assert b == sum(bits[k] for k in sent[seq])
            action = {(): 0, ("right",): 4, ("up",): 1}[tuple(sent[seq])]
            assert r["actions"][a] == action


def test_reload_resumes_the_same_game(tmp_path):
    s = fast_settings(tmp_path, team=TeamConfig(people=2, max_steps=60), grace_s=10.0)
    with running_server(s) as base:

        async def scenario():
            ta, tb = await join(base), await join(base)
            stop = asyncio.Event()
            b = asyncio.create_task(play_bot(base, token=tb, max_seconds=30))
            # A plays a few ticks, then its tab closes.
            first = await play_bot(base, token=ta, stop=stop, max_seconds=30, keys=_stop_at(stop))
            assert first.assigned is not None and first.end is None
            await asyncio.sleep(0.5)
            again = await play_bot(base, token=ta, max_seconds=30)
            return first, again, await b

        first, again, other = run(scenario())
    assert again.assigned["resumed"] and again.assigned["game"] == first.assigned["game"]
    assert again.assigned["t"] >= max(first.ticks)
    assert again.end["complete"] and other.end["complete"]
    db = Database(s.db_url, create=False)
    g = db.games()[0]
    assert g["status"] == "complete" and g["ticks"] == 60
    db.close()


def _stop_at(stop: asyncio.Event):
    def keys(n: int) -> list[str]:
        if n >= 10:
            stop.set()
        return ["down"]

    return keys


def test_partner_gone_past_grace_ends_incomplete(tmp_path):
    s = fast_settings(tmp_path, team=TeamConfig(people=2, max_steps=400), grace_s=0.6)
    with running_server(s) as base:

        async def scenario():
            ta, tb = await join(base), await join(base)
            stop = asyncio.Event()
            b = asyncio.create_task(play_bot(base, token=tb, max_seconds=30))
            await play_bot(base, token=ta, stop=stop, max_seconds=30, keys=_stop_at(stop))
            other = await b
            back = await play_bot(base, token=ta, max_seconds=5)
            return other, back

        other, back = run(scenario())
    assert other.end is not None and not other.end["complete"]
    assert other.end["reason"] == "participant_left" and other.end["code"]  # credited
    assert back.end["reason"] == "finished" and back.end["code"] is None  # the leaver
    db = Database(s.db_url, create=False)
    g = db.games()[0]
    assert g["status"] == "incomplete" and g["end_reason"] == "participant_left"
    ds = export_dataset(db)
    assert ds.meta["games"][0]["status"] == "incomplete"
    with pytest.raises(Exception, match="no complete games"):
        export_dataset(db, complete_only=True)
    db.close()


def test_lobby_timeout_is_explained(tmp_path):
    s = fast_settings(tmp_path, lobby_timeout_s=0.5)
    with running_server(s) as base:
        r = run(play_bot(base, max_seconds=5))
    assert r.assigned is None
    assert r.errors and r.errors[0]["type"] == "lobby_timeout"
    assert "No teammate joined" in r.errors[0]["message"]


def test_mixed_team_person_simulated_human_and_robot(tmp_path):
    team = TeamConfig(people=1, sim_humans=1, sim_model="assigned", robot="random", max_steps=25)
    s = fast_settings(tmp_path, team=team)
    with running_server(s) as base:
        r = run(play_bot(base, keys=lambda n: ["up"], max_seconds=30))
        with admin_client(base) as http:
            got = http.get("/api/admin/export", params={"complete_only": "true"})
    assert r.end and r.end["complete"] and r.assigned["kinds"] == ["person", "sim", "robot"]
    assert got.status_code == 200
    path = tmp_path / "mixed.parquet"
    path.write_bytes(got.content)
    ds = read_dataset(path)
    assert ds.is_robot.tolist() == [False, False, True]
    assert (ds.leader[0, :, 2] == -1).all()  # the robot has no assigned leader
    assert (ds.leader[0, :, :2] >= 0).all()
    assert ds.leader[0, 0, 0] != 2  # humans never follow the robot
    robot_steps = np.abs(np.diff(ds.agent_pos[0, :, 2], axis=0)).sum(-1)
    assert set(np.round(robot_steps).tolist()) <= {0.0, 5.0}  # robot speed 5


def test_http_api_security(server):
    base, _ = server
    with httpx.Client(base_url=base, trust_env=False) as http:
        page = http.get("/")
        assert page.status_code == 200
        assert "script-src 'self'" in page.headers["content-security-policy"]
        assert page.headers["x-frame-options"] == "DENY"
        for path in ("/api/admin/studies", "/api/admin/games", "/api/admin/export"):
            r = http.get(path)
            assert r.status_code == 401
            r = http.get(path, headers={"authorization": "Bearer wrong-token"})
            assert r.status_code == 401
        assert http.post("/api/join", json={"study": "nope"}).status_code == 404
        assert http.post("/api/join", json={"study": "a b"}).status_code == 422
        assert http.post("/api/join", json={"extra": 1}).status_code == 422
        big = http.post("/api/join", content=b"{" + b" " * 40000 + b"}")
        assert big.status_code == 413
        assert http.get("/api/join").status_code == 405
    with admin_client(base) as http:
        r = http.post("/api/admin/studies", json={"name": "<b>x</b>", "people": 3, "robot": "stay"})
        assert r.status_code == 201
        sid = r.json()["id"]
        assert (
            http.post("/api/admin/studies", json={"name": "x", "robot": "nope"}).status_code == 400
        )
        studies = {s["id"]: s for s in http.get("/api/admin/studies").json()}
        assert studies[sid]["name"] == "<b>x</b>"  # stored as given; pages use textContent
        assert studies[sid]["team"]["people"] == 3
        assert http.get("/api/admin/stats").json()["ticks"] > 0
        assert http.get("/api/admin/games", params={"study": "../x"}).status_code == 422


def test_replay_api_db_and_file(tmp_path):
    sim = simulate_dataset(2, 2, 2, seed=3, config=GameConfig(max_steps=40))
    f = write_dataset(sim, tmp_path / "sim.parquet")
    s = fast_settings(tmp_path, replay_data=(str(f),), models=(str(tmp_path / "none.eqx"),))
    with running_server(s) as base:
        run(_two_players(base))
        with admin_client(base) as http:
            listing = http.get("/api/admin/replay/games").json()
            assert listing["models"] == ["none", "heading", "none-2"]
            sources = {g["source"] for g in listing["games"]}
            assert sources == {"db", "file0"}
            db_game = next(g for g in listing["games"] if g["source"] == "db")
            r = http.get("/api/admin/replay/game", params={"source": "db", "id": db_game["id"]})
            j = r.json()
            assert r.status_code == 200 and j["graph"] is not None
            assert len(j["pos"]) == j["length"] == 31 and j["kinds"] == ["person", "person"]
            assert len(j["graph"]["w"]) == 31 and len(j["graph"]["leader"][0]) == 2
            file_game = next(g for g in listing["games"] if g["source"] == "file0")
            j = http.get(
                "/api/admin/replay/game",
                params={"source": "file0", "id": file_game["id"], "model": "none-2"},
            ).json()
            assert j["graph"] is None and "no such model file" in j["graph_message"]
            assert len(j["pos"]) == int(sim.length[0])
            bad = http.get("/api/admin/replay/game", params={"source": "x", "id": 1})
            assert bad.status_code == 422
            missing = http.get("/api/admin/replay/game", params={"source": "db", "id": 999})
            assert missing.status_code == 400


def test_ws_rejects_cross_site_and_bad_order(server):
    base, _ = server
    ws_url = "ws" + base[4:] + "/ws"

    async def scenario():
        out = []
        try:
            async with connect(ws_url, proxy=None, origin="http://evil.example") as ws:
                await ws.recv()
        except Exception as e:
            out.append(type(e).__name__)
        async with connect(ws_url, proxy=None) as ws:
            await ws.send(json.dumps({"type": "keys", "seq": 1, "held": []}))
            out.append(json.loads(await ws.recv())["code"])
        token = await join(base)
        async with connect(ws_url, proxy=None) as ws:
            await ws.send(json.dumps({"type": "hello", "v": 1, "token": token}))
            await ws.recv()  # lobby
            await ws.send(json.dumps({"type": "keys", "seq": 5, "held": []}))
            await ws.send(json.dumps({"type": "keys", "seq": 5, "held": []}))
            out.append(json.loads(await ws.recv())["code"])
        async with connect(ws_url, proxy=None) as ws:
            await ws.send(json.dumps({"type": "hello", "v": 1, "token": "x" * 43}))
            out.append(json.loads(await ws.recv())["code"])
        return out

    assert run(scenario()) == ["InvalidStatus", "out_of_order", "out_of_order", "unknown_token"]


async def _watch_while_playing(base: str, n_players: int) -> tuple[list, list[dict]]:
    """Play with `n_players` bots while polling the researcher's live view."""
    from .conftest import ADMIN

    bots = [
        asyncio.create_task(play_bot(base, keys=k, max_seconds=60))
        for k in (_keys_right_then_up, _keys_left, lambda n: ["down"])[:n_players]
    ]
    seen: list[dict] = []
    auth = {"authorization": f"Bearer {ADMIN}"}
    async with httpx.AsyncClient(base_url=base, headers=auth, trust_env=False) as http:
        while not all(b.done() for b in bots):
            live = (await http.get("/api/admin/live", timeout=30)).json()
            for g in live:
                r = await http.get(f"/api/admin/live/{g['id']}", timeout=60)
                if r.status_code == 200:
                    seen.append(r.json())
            await asyncio.sleep(0.05)
        gone = await http.get("/api/admin/live/999999", timeout=30)
    assert gone.status_code == 404 and "not live" in gone.json()["detail"]
    return await asyncio.gather(*bots), seen


def test_people_play_the_adversarial_task_with_the_lfg_robot(tmp_path):
    team = TeamConfig(
        people=2, robot="LFG_influential_pursuer", robot_task="adversarial", max_steps=60
    )
    s = fast_settings(tmp_path, team=team, warm_live_view=True)
    with running_server(s) as base:
        (a, b), seen = run(_watch_while_playing(base, 2))
        with admin_client(base) as http:
            got = http.get("/api/admin/export", params={"complete_only": "true"})
    for r in (a, b):
        assert r.end and r.end["complete"] and r.assigned["task"] == "adversarial"
        assert r.assigned["leader"] == -1  # nobody is assigned a leader in Sec. V
        assert "Capture a goal" in r.assigned["instruction"]
        assert "robot" in r.assigned["instruction"]
    # The live view followed the game: steps advance, the graph has arrows, the robot's
    # target is one of the people.
    assert len(seen) >= 2 and seen[-1]["t"] > seen[0]["t"]
    assert any(x["graph"]["edges"] for x in seen)
    assert all(x["robot_target"] in (0, 1) for x in seen)
    assert seen[-1]["kinds"] == ["person", "person", "robot"]
    path = tmp_path / "adv.parquet"
    path.write_bytes(got.content)
    ds = read_dataset(path)
    assert ds.is_robot.tolist() == [False, False, True]
    robot_steps = np.abs(np.diff(ds.agent_pos[0, :, 2], axis=0)).sum(-1)
    assert robot_steps.max() == pytest.approx(5.0, abs=1e-3)  # the LFG robot moved, at speed 5


@pytest.mark.parametrize("robot", ["LFG_closest_pursuer", "LFG_plan_closest"])
def test_a_simulated_human_fills_a_seat_in_the_cooperative_task(tmp_path, robot):
    team = TeamConfig(
        people=1,
        sim_humans=1,
        sim_model="task",
        robot=robot,
        robot_task="cooperative",
        max_steps=30,
    )
    s = fast_settings(tmp_path, team=team)
    with running_server(s) as base:
        r = run(play_bot(base, keys=lambda n: ["up"], max_seconds=60))
    assert r.end and r.end["complete"] and r.assigned["kinds"] == ["person", "sim", "robot"]
    said = r.assigned["instruction"]
    assert "only the robot" in said and not re.search(r"\bg\d", said)  # g* is never named
    db = Database(s.db_url, create=False)
    (game,) = db.games()
    db.close()
    assert game["task"]["kind"] == "cooperative" and game["config"]["robot_captures"] is False
