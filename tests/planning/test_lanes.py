"""Games played in lanes (`lfg.game.lanes`) end exactly as they do in `play`."""

from __future__ import annotations

import numpy as np
import pytest
from tiny_model import tiny_params

from lfg.errors import LfgError
from lfg.experiments.tasks import CellSpec, initial_conditions, run_cell
from lfg.game.lanes import lane_period, play_lanes
from lfg.game.rollout import play
from lfg.humans.presets import load_humans
from lfg.planning.registry import make_policy

# Compared: everything but agent_vel (the last move, which `play` zeroes one step after a
# game ends and so keeps only for the games that end on its last step).
FIELDS = ("agent_pos", "goal_alive", "captured_at", "first_captured", "t", "done")


def _cell(kind="adversarial", games=10, max_steps=400, seed=3):
    cell = CellSpec(kind, 4, 2, games, seed, max_steps)
    preset = load_humans(None)
    state, task, key = initial_conditions(cell)
    return preset.humans, preset.game(cell.config()), state, task, key


def _assert_same_ends(key, state, config, humans, robot, task, **kw):
    want = play(key, state, config, humans, robot, task=task).final
    got = play_lanes(key, state, config, humans, robot, task=task, **kw)
    t = np.asarray(want.t)
    # The games end at different steps, so lanes were refilled at several boundaries.
    assert len(set((t // 10).tolist())) > 3
    for f in FIELDS:
        np.testing.assert_array_equal(np.asarray(getattr(got, f)), np.asarray(getattr(want, f)), f)


@pytest.mark.parametrize(
    ("kind", "name", "settings"),
    [
        ("adversarial", "LFG_closest_pursuer", {}),
        # A planning clock of 3 steps: refills every lcm(2, 3, 5) = 30 steps.
        ("cooperative", "LFG_plan_closest", {"horizon": 6, "replan_every": 3}),
        ("adversarial", "lead_from_ahead", {}),
    ],
)
def test_lanes_end_every_game_as_play_does(kind, name, settings):
    humans, config, state, task, key = _cell(kind)
    model = tiny_params() if name.startswith("LFG") else None
    robot = make_policy(name, kind, model, **settings) if model else make_policy(name, kind)
    _assert_same_ends(key, state, config, humans, robot, task, lanes=3)


def test_lane_period_is_the_models_common_clock():
    humans = load_humans(None).humans
    plan = make_policy("LFG_plan_closest", "adversarial", tiny_params(), horizon=6, replan_every=3)
    assert lane_period(humans, plan) == 30  # model down-sampling 2, planning 3, walks 5
    assert lane_period(humans, make_policy("lead_from_ahead", "adversarial")) == 1
    # Noisy humans and a random robot draw numbers while playing: no lanes.
    assert lane_period(load_humans("noisy").humans) is None
    assert lane_period(humans, make_policy("random", "adversarial")) is None


def test_models_that_cannot_play_in_lanes_and_bad_settings_are_refused():
    humans, config, state, task, key = _cell(games=2)
    lead = make_policy("lead_from_ahead", "adversarial")
    with pytest.raises(LfgError, match="lane_period"):
        play_lanes(key, state, config, humans, make_policy("random", "adversarial"), task=task)
    for field, kw in (("lanes", {"lanes": 0}), ("chunk", {"chunk": 2.5})):
        with pytest.raises(LfgError, match=field):
            play_lanes(key, state, config, humans, lead, task=task, **kw)


def test_run_cell_gives_the_same_outcomes_with_and_without_lanes(monkeypatch):
    import lfg.experiments.tasks as tasks

    laned = []
    monkeypatch.setattr(tasks, "play_lanes", lambda *a, **k: laned.append(1) or play_lanes(*a, **k))
    cell = CellSpec("cooperative", 4, 3, 8, 11, 400)
    # One robot: lanes against whole play of each robot kind is test_lanes_end_every_game.
    robots = {"lfg": make_policy("LFG_influential_pursuer", "cooperative", tiny_params())}
    a = run_cell(cell, robots, lanes=2)  # 8 games: at least 3 per lane
    assert len(laned) == 1
    b = run_cell(cell, robots, lanes=None)
    run_cell(cell, robots, lanes=4)  # 2 games per lane: too few to gain, played whole
    assert len(laned) == 1
    for f in ("game_time", "success", "captured"):
        np.testing.assert_array_equal(getattr(a["lfg"], f), getattr(b["lfg"], f))
    assert a["lfg"].trajectory is None
    kept = run_cell(cell, robots, keep_trajectories=True, lanes=2)
    assert kept["lfg"].trajectory is not None  # trajectories: played whole, not in lanes


def test_a_sweep_in_lanes_ends_every_game_of_every_point_as_the_sweep_does():
    from dataclasses import replace

    from lfg.game.lanes import play_sweep_lanes
    from lfg.game.params import stack_settings
    from lfg.game.rollout import play_sweep

    humans, config, state, task, key = _cell("adversarial", games=8, max_steps=300)
    points = [humans, replace(humans, follow_goal_share=0.25), replace(humans, theta_goal=0.9)]
    configs = stack_settings([config, replace(config, body_radius=6.0), config])
    robot = make_policy("lead_from_ahead", "adversarial")
    stack = stack_settings(points)
    want = play_sweep(key, state, configs, stack, robot, task=task)
    got = play_sweep_lanes(key, state, configs, stack, robot, task=task, lanes=3)
    t = np.asarray(want.t)
    assert t.shape == (3, 8) and len(set((t // 10).ravel().tolist())) > 3
    assert len({tuple(row) for row in t.tolist()}) > 1  # the points play differently
    for f in FIELDS:
        np.testing.assert_array_equal(np.asarray(getattr(got, f)), np.asarray(getattr(want, f)), f)
    with pytest.raises(LfgError, match="lane_period"):
        play_sweep_lanes(key, state, configs, stack, make_policy("random", "adversarial"))
