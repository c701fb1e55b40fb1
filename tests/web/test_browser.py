"""End to end in a real browser: two pages join, get paired, press arrows, finish a game."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lfg.data.parquet import read_dataset, write_dataset
from lfg.game.actions import ACTION_DELTA
from lfg.web.db import Database
from lfg.web.settings import TeamConfig

from .conftest import fast_settings, running_server

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--disable-dev-shm-usage",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
# Skipped without chromium, failed instead under LFG_REQUIRE_BROWSER=1 (tests/conftest.py).
pytestmark = pytest.mark.browser(
    CHROMIUM, reason="Debian's chromium is not installed (.ci/run installs it)"
)


def test_two_browsers_play_a_game(tmp_path):
    from playwright.sync_api import sync_playwright

    steps = 60
    s = fast_settings(tmp_path, team=TeamConfig(people=2, max_steps=steps), countdown_s=0.5)
    with running_server(s) as base, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            pages = [browser.new_context().new_page() for _ in range(2)]
            for page in pages:
                page.goto(base + "/")
            for page in pages:
                page.wait_for_selector("body[data-phase=playing]", timeout=30_000)
            pages[0].keyboard.down("ArrowRight")
            pages[1].keyboard.down("ArrowUp")
            for page in pages:
                page.wait_for_selector("body[data-phase=ended]", timeout=30_000)
            codes = [page.text_content("#code") for page in pages]
            slots = [int(page.get_attribute("body", "data-you")) for page in pages]
            title = pages[0].text_content("#ov-title")
            pages[0].screenshot(path=str(tmp_path / "end.png"))
        finally:
            browser.close()
    assert all(c and len(c) == 10 for c in codes) and codes[0] != codes[1]
    assert "thank you" in title.lower()
    assert sorted(slots) == [0, 1]

    db = Database(s.db_url, create=False)
    (game,) = db.games()
    ticks = db.ticks(game["id"])
    db.close()
    assert game["status"] == "complete" and len(ticks) == steps
    right, up = slots
    # From the tick each key arrived at, the log holds that key and its action, and the
    # agent moved one unit that way every tick, except where the body rule stopped it: then
    # the move would have ended inside another agent's body.
    contact = 2 * s.team.game_config().body_radius
    every = np.array([game["agent_pos0"]] + [r["pos"] for r in ticks], dtype=float)
    for slot, bit, action, axis, sign in ((right, 8, 4, 0, 1), (up, 1, 1, 1, 1)):
        pressed = [r for r in ticks if r["keys"][slot][1] >= 1]
        assert len(pressed) >= steps // 3, f"slot {slot}: key seen in {len(pressed)} ticks"
        first = pressed[0]["t"]
        held = ticks[first:]
        assert all(r["keys"][slot][0] == bit and r["actions"][slot] == action for r in held)
        pos = every[:, slot, axis]
        moved = np.diff(pos)[first:]
        inside = pos[first + 1 :] < 500
        # Positions are float32: a unit step that crosses 256 rounds to the coarser ulp and
        # differs from 1 by up to 1.5e-5, more than isclose's default rtol allows.
        stopped = np.isclose(moved, 0.0, atol=1e-4)
        unit = np.isclose(moved, sign, atol=1e-4)
        assert np.all((unit | stopped)[inside]), (moved, pos, every[first:])
        for k in np.flatnonzero(stopped & inside) + first:
            wanted = every[k, slot].copy()
            wanted[axis] += sign
            others = np.delete(every[k : k + 2], slot, axis=1).reshape(-1, 2)
            assert np.linalg.norm(others - wanted, axis=1).min() < contact, f"tick {k}"
        assert stopped[inside].mean() < 0.5
        assert all(r["actions"][slot] == 0 for r in ticks[:first])


def test_three_people_and_the_lfg_robot_play_the_adversarial_task_watched_live(tmp_path):
    from playwright.sync_api import sync_playwright

    from .conftest import ADMIN

    # Long enough (10 s at 20 ticks a second) that the game is still live at the live
    # list's next poll after the click, on a loaded 2-core machine too: at 120 steps the
    # game once ended first in CI, and the list the test read back was empty.
    steps = 200
    team = TeamConfig(
        people=3, robot="LFG_influential_pursuer", robot_task="adversarial", max_steps=steps
    )
    # The live view's graph is compiled before the game starts: a short game may otherwise
    # end before a slow machine has compiled it.
    s = fast_settings(tmp_path, team=team, countdown_s=1.0, warm_live_view=True)
    with running_server(s) as base, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            pages = [browser.new_context().new_page() for _ in range(3)]
            for page in pages:
                page.goto(base + "/")
            admin = browser.new_context().new_page()
            admin.goto(base + "/admin")
            admin.fill("#token", ADMIN)
            admin.click("#refresh")
            for page in pages:
                page.wait_for_selector("body[data-phase=playing]", timeout=60_000)
            said = pages[0].text_content("#instruction")
            for page, key in zip(pages, ("ArrowRight", "ArrowUp", "ArrowLeft"), strict=True):
                page.keyboard.down(key)
            admin.click("#refresh")
            admin.wait_for_selector("#live-games button", timeout=30_000)
            # The list is polled every 2 s; its rows are kept, so the button clicked is the
            # one shown, and it is the same button after the next poll. That poll is waited
            # for first, while the game is surely live; the graph's arrows come after.
            admin.eval_on_selector("#live-games button", "b => { b.dataset.mark = 'kept'; }")
            t_listed = admin.text_content("#live-games tr td:nth-child(4)")
            admin.click("#live-games button")
            admin.wait_for_function(
                """t => {
                    const td = document.querySelector('#live-games tr td:nth-child(4)');
                    return td !== null && td.textContent !== t;
                }""",
                arg=t_listed,
                timeout=30_000,
            )
            kept = admin.eval_on_selector_all(
                "#live-games button", "bs => bs.map(b => [b.dataset.mark || '', b.textContent])"
            )
            assert kept == [["kept", "watching"]], kept
            # The live view draws the graph's arrows while the game runs.
            admin.wait_for_selector("#live-canvas[data-arrows=shown]", timeout=60_000)
            assert int(admin.get_attribute("#live-canvas", "data-edges")) > 0
            t_seen = int(admin.get_attribute("#live-canvas", "data-t"))
            admin.screenshot(path=str(tmp_path / "live.png"))
            for page in pages:
                page.wait_for_selector("body[data-phase=ended]", timeout=60_000)
            codes = [page.text_content("#code") for page in pages]
            slots = [int(page.get_attribute("body", "data-you")) for page in pages]
        finally:
            browser.close()
    assert "Capture a goal" in said and "robot" in said
    assert all(c and len(c) == 10 for c in codes) and sorted(slots) == [0, 1, 2]
    assert 0 < t_seen <= steps

    db = Database(s.db_url, create=False)
    (game,) = db.games()
    ticks = db.ticks(game["id"])
    db.close()
    assert game["status"] == "complete" and game["kinds"] == ["person"] * 3 + ["robot"]
    # The record holds every person's keys and the LFG robot's moves.
    for slot, bit in zip(slots, (8, 1, 4), strict=True):
        assert any(r["keys"][slot] and r["keys"][slot][0] == bit for r in ticks), slot
    every = np.array([game["agent_pos0"]] + [r["pos"] for r in ticks], dtype=float)
    robot = every[:, 3]
    moved = np.abs(np.diff(robot, axis=0)).sum(-1)
    acts = np.array([r["actions"][3] for r in ticks])
    # The log holds the robot's moves: it moves 5 units a step (less at the canvas edge),
    # only when its action says so, and a move it chose but did not make was stopped by the
    # body rule (it pushes against a person it pursues) or by the canvas edge. (With people
    # who hold one key, the planner often chooses to stay for long stretches.)
    assert (acts > 0).any() and (moved[acts == 0] == 0).all()
    assert moved.max() == pytest.approx(5.0, abs=1e-3) and (moved <= 5.0 + 1e-3).all()
    contact = 2 * s.team.game_config().body_radius
    for k in np.flatnonzero((acts > 0) & (moved == 0)):
        want = robot[k] + 5.0 * ACTION_DELTA[acts[k]]
        people = every[k : k + 2, :3].reshape(-1, 2)
        blocked = np.linalg.norm(people - want, axis=1).min() < contact
        assert blocked or not ((want >= 0) & (want <= 500)).all(), f"tick {k}"
    # The exported dataset holds the same: each person's key as its action, the robot's moves.
    from lfg.web.export import export_dataset

    db = Database(s.db_url, create=False)
    write_dataset(export_dataset(db, complete_only=True), tmp_path / "study.parquet")
    db.close()
    ds = read_dataset(tmp_path / "study.parquet")
    for slot, action in zip(slots, (4, 1, 3), strict=True):  # right, up, left
        assert (ds.action[0, :, slot] == action).sum() > steps // 3, slot
    assert np.allclose(ds.agent_pos[0, :, 3], robot)
    assert ds.is_robot.tolist() == [False, False, False, True]
