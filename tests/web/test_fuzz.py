"""Fuzzing the WebSocket and HTTP API with malformed input while a game is being played.

The server must answer bad input with an error (WebSocket: an error message, then a
closed connection; HTTP: a 4xx status), never crash, and keep the other game running.
"""

from __future__ import annotations

import asyncio
import json
import threading

import httpx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from lfg.web.bot import join, play_bot
from lfg.web.settings import TeamConfig

from .conftest import ADMIN, admin_client, fast_settings, running_server

SERVER_TYPES = {"error", "lobby", "pong", "assigned", "tick", "start", "end", "lobby_timeout"}
FUZZ = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """A server, a participant token, and a two-player game running in the background."""
    tmp = tmp_path_factory.mktemp("fuzz")
    s = fast_settings(
        tmp, team=TeamConfig(people=2, max_steps=160), messages_per_s=200.0, message_burst=400
    )
    with running_server(s) as base:
        # The fuzzed participant waits in a study of three, so it never joins the game below.
        with admin_client(base) as http:
            sid = http.post("/api/admin/studies", json={"name": "fuzz", "people": 3}).json()["id"]
        token = asyncio.run(join(base, study=sid))
        result: dict = {}

        def game() -> None:
            async def both():
                return await asyncio.gather(
                    play_bot(base, seed=1, max_seconds=60), play_bot(base, seed=2, max_seconds=60)
                )

            result["bots"] = asyncio.run(both())

        t = threading.Thread(target=game, daemon=True)
        t.start()
        yield base, token, t, result
        t.join(60)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=30),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner),
    max_leaves=12,
)
near_valid = st.fixed_dictionaries(
    {"type": st.sampled_from(["hello", "keys", "ping", "HELLO", "", "tick"])},
    optional={
        "v": json_values,
        "token": st.text(max_size=80) | json_values,
        "seq": st.integers(min_value=-(2**70), max_value=2**70) | json_values,
        "held": st.lists(st.sampled_from(["up", "down", "left", "right", "UP", "x"]), max_size=6)
        | json_values,
        "extra": json_values,
    },
).map(json.dumps)
frames = st.one_of(
    st.text(max_size=200),
    json_values.map(json.dumps),
    near_valid,
    st.binary(max_size=100),
    st.integers(min_value=1025, max_value=70000).map(lambda n: '{"type":"ping","seq":' + " " * n),
)


def _exchange(base: str, msgs: list) -> list[dict]:
    """Send frames on one connection; return every JSON reply until the server closes."""
    replies = []
    with connect("ws" + base[4:] + "/ws", proxy=None, open_timeout=10, close_timeout=2) as ws:
        try:
            for m in msgs:
                ws.send(m)
            while True:
                raw = ws.recv(timeout=3)
                replies.append(json.loads(raw))
        except ConnectionClosed:
            pass
        except TimeoutError:
            replies.append({"type": "__still_open__"})
    return replies


@FUZZ
@given(st.lists(frames, min_size=1, max_size=4), st.booleans())
def test_websocket_survives_malformed_messages(live, msgs, hello_first):
    base, token, _, _ = live
    if hello_first:
        msgs = [json.dumps({"type": "hello", "v": 1, "token": token}), *msgs]
    replies = _exchange(base, msgs)
    for r in replies:
        assert r["type"] in SERVER_TYPES | {"__still_open__"}, r
        if r["type"] == "error":
            assert r["code"] != "internal", r
    errors = [r for r in replies if r["type"] == "error"]
    if replies and replies[-1]["type"] == "__still_open__":
        # Only a connection that sent nothing wrong stays open (a valid hello, keys, pings).
        assert not errors
    with httpx.Client(base_url=base, trust_env=False) as http:
        assert http.get("/api/health").json()["ok"]


paths = st.sampled_from(
    [
        "/api/join",
        "/api/health",
        "/api/admin/studies",
        "/api/admin/games",
        "/api/admin/export",
        "/api/admin/replay/game",
        "/api/admin/participants",
        "/static/../../etc/passwd",
        "/static/%2e%2e/%2e%2e/etc/passwd",
        "/nope",
    ]
)


@FUZZ
@given(
    method=st.sampled_from(["GET", "POST", "PUT", "DELETE"]),
    path=paths,
    body=st.one_of(json_values.map(json.dumps), st.binary(max_size=300), st.just("")),
    query=st.dictionaries(
        st.sampled_from(["study", "id", "source", "model", "complete_only", "reset", "x"]),
        st.text(max_size=20),
        max_size=3,
    ),
    admin=st.booleans(),
)
def test_http_api_answers_errors_not_crashes(live, method, path, body, query, admin):
    base, _, _, _ = live
    headers = {"authorization": f"Bearer {ADMIN}"} if admin else {}
    headers["content-type"] = "application/json"
    with httpx.Client(base_url=base, trust_env=False, timeout=30) as http:
        r = http.request(method, path, content=body, params=query, headers=headers)
        assert r.status_code < 500, (r.status_code, r.text)
        if "etc/passwd" in path:
            assert "root:" not in r.text
        if path.startswith("/api/admin") and not admin:
            assert r.status_code in (401, 404, 405)


def test_the_other_game_kept_running(live):
    """Runs after the fuzzing: the background game finished whole."""
    _, _, thread, result = live
    thread.join(60)
    bots = result["bots"]
    for b in bots:
        assert b.end is not None and b.end["complete"], (b.end, b.errors)
        assert sorted(b.ticks) == list(range(1, 161))
