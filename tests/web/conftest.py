"""Servers for the web tests: in-process (fast, shares JAX compiles) or a real `lfg serve`."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import httpx
import pytest

from lfg.bench.serve import free_port
from lfg.web.settings import Settings, TeamConfig

ADMIN = "test-admin-token"


@contextmanager
def running_server(settings: Settings) -> Iterator[str]:
    """Serve `settings` on 127.0.0.1 in a thread; yield the base URL; shut it down."""
    import uvicorn

    from lfg.web.app import create_app

    settings = replace(settings, host="127.0.0.1", port=free_port(), admin_token=ADMIN)
    config = uvicorn.Config(
        create_app(settings),
        host="127.0.0.1",
        port=settings.port,
        log_level="warning",
        ws_per_message_deflate=False,
        ws_max_size=64 * 1024,
        timeout_graceful_shutdown=3,
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the test server did not start")
        time.sleep(0.02)
    try:
        yield f"http://127.0.0.1:{settings.port}"
    finally:
        server.should_exit = True
        thread.join(30)


def fast_settings(tmp_path, **kw) -> Settings:
    """Short games and waits, so a whole game takes a second or two."""
    team = kw.pop("team", TeamConfig(people=2, n_goals=2, max_steps=30))
    base = dict(
        db_url=f"sqlite:///{tmp_path}/lfg.sqlite",
        tick_rate=20.0,
        team=team,
        countdown_s=0.2,
        lobby_timeout_s=20.0,
        grace_s=5.0,
        joins_per_s=1000.0,
        join_burst=1000,
        # Compiling the live view's graph costs seconds per team shape; only the tests that
        # watch a game live turn it on.
        warm_live_view=False,
    )
    base.update(kw)
    return Settings(**base)


def admin_client(base: str) -> httpx.Client:
    return httpx.Client(
        base_url=base, headers={"authorization": f"Bearer {ADMIN}"}, trust_env=False, timeout=30
    )


def run(coro):
    return asyncio.run(coro)


@pytest.fixture
def server(tmp_path):
    """A fresh server with fast settings; yields (base URL, settings)."""
    s = fast_settings(tmp_path)
    with running_server(s) as base:
        yield base, s
