"""Grouped cell jobs: one compiled game for several policies, each with its own results."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.experiments.tasks import CellSpec, run_cell, run_cell_job, run_policy_job
from lfg.model.checkpoint import load_model
from lfg.models import shipped_model_path
from lfg.planning.registry import make_policy

CELL = ("adversarial", 3, 2, 4, 11)


def test_a_grouped_job_gives_each_policys_own_results():
    names = ["random", "to_one_pursuer"]
    grouped = run_cell_job(*CELL, [(n, None) for n in names], None, 20, 200)
    alone = [run_policy_job(*CELL, n, None, 20, 200) for n in names]
    assert grouped == alone
    # The policies really differ (the switch does not play one policy twice).
    assert len({tuple(r["game_time"]) for r in grouped}) > 1


def test_lfg_variants_in_one_job_match_separate_jobs():
    path = shipped_model_path("3p")
    variants = [
        ("LFG_closest_pursuer", None),
        ("LFG_influential_pursuer", {"flat": 0.0, "no_followers": "closest"}),
    ]
    grouped = run_cell_job(*CELL, variants, path, 20, 30)
    # Each variant alone, as its own policy object in its own cell run.
    model = load_model(path)
    cell = CellSpec(*CELL, 30)
    for (name, planner), got in zip(variants, grouped, strict=True):
        pol = make_policy(name, CELL[0], model, horizon=20, **(planner or {}))
        alone = run_cell(cell, {name: pol})[name]
        assert got["game_time"] == alone.game_time.tolist()
        assert got["captured"] == alone.captured.tolist()


def test_planner_settings_on_a_baseline_are_refused():
    with pytest.raises(LfgError, match="planner"):
        run_cell_job(*CELL, [("random", {"flat": 0.0})], None, 20, 60)


def test_a_planners_own_horizon_wins_over_the_cells_k():
    from lfg.experiments.tasks import _playable

    path = str(shipped_model_path("3p"))
    settings = {"horizon": 40, "segments": [10, 30], "leading": True}
    (pol,) = _playable("adversarial", [("LFG_plan_closest", settings)], path, 20)
    assert (pol.horizon, pol.segments, pol.leading is not None) == (40, (10, 30), True)
    (default,) = _playable("adversarial", [("LFG_plan_closest", None)], path, 20)
    assert default.horizon == 20


def test_runs_are_grouped_by_the_family_that_shares_a_compilation():
    from lfg.experiments.tasks import group_runs, ungroup

    pols = ("random", "LFG_plan_closest", "LFG_closest_pursuer", "stay", "LFG_influential_pursuer")
    runs = [("adversarial", 4, 2, 3, 9, p, None) for p in pols]
    runs.append(("adversarial", 3, 2, 3, 9, "random", None))
    jobs, members = group_runs(runs, "model.eqx", 20, 100, None)
    named = [[p for p, _ in job[5]] for job in jobs]
    # Model policies first (the larger cell first), the planners together (one
    # BranchRobot), the switchable baselines together per cell.
    assert named[0] == ["LFG_plan_closest", "LFG_closest_pursuer", "LFG_influential_pursuer"]
    assert named[1:] == [["random", "stay"], ["random"]]
    # Every run is answered once, in the order given.
    results = [[{"run": i} for i in idx] for idx in members]
    assert [r["run"] for r in ungroup(members, results)] == list(range(len(runs)))


def test_a_sweep_job_plays_each_preset_as_its_own_cell_job():
    from lfg.experiments.tasks import run_sweep_job
    from lfg.humans.presets import load_humans

    base = load_humans(None).to_dict()
    sweep = [base, {**base, "follow_goal_share": 0.25, "theta_goal": 0.9}]
    names = [("random", None), ("to_one_pursuer", None)]
    together = run_sweep_job(*CELL, names, None, 20, 200, sweep)
    assert len(together) == 2 and all(len(r) == 2 for r in together)
    assert together[0] != together[1]  # the presets play differently
    for point, h in zip(together, sweep, strict=True):
        alone = run_cell_job(*CELL, names, None, 20, 200, h)
        # One batched program against one per preset: the same games but for rare
        # near-ties of rounding (docs/testing.md).
        for got, want in zip(point, alone, strict=True):
            same = [a == b for a, b in zip(got["game_time"], want["game_time"], strict=True)]
            assert sum(same) >= 3, (got, want)


def test_a_sweep_of_games_with_and_without_bodies_is_refused():
    from lfg.experiments.tasks import run_cell_sweep
    from lfg.humans.presets import load_humans

    base = load_humans(None)
    off = dataclasses.replace(base, body_radius=0.0)
    with pytest.raises(LfgError, match="body_radius"):
        run_cell_sweep(
            CellSpec(*CELL, 50), {"r": make_policy("random", "adversarial")}, [base, off]
        )


def test_a_sweep_over_body_radii_plays_each_preset_as_its_own_cell():
    from lfg.experiments.tasks import run_cell_sweep
    from lfg.humans.presets import load_humans

    base = load_humans(None)
    presets = [base, dataclasses.replace(base, body_radius=6.0)]
    cell = CellSpec(*CELL, 200)
    policies = {"r": make_policy("to_one_pursuer", "adversarial")}
    together = run_cell_sweep(cell, policies, presets)
    for point, p in zip(together, presets, strict=True):
        alone = run_cell(cell, policies, p, lanes=None)["r"]
        same = np.asarray(point["r"].game_time) == np.asarray(alone.game_time)
        assert same.sum() >= 3, (point["r"].game_time, alone.game_time)


def test_a_sweep_plays_in_lanes_with_the_same_outcomes(monkeypatch):
    import lfg.experiments.tasks as tasks
    from lfg.game.lanes import play_sweep_lanes
    from lfg.humans.presets import load_humans

    laned = []
    monkeypatch.setattr(
        tasks, "play_sweep_lanes", lambda *a, **k: laned.append(1) or play_sweep_lanes(*a, **k)
    )
    base = load_humans(None)
    presets = [base, dataclasses.replace(base, body_radius=6.0)]
    cell = CellSpec("adversarial", 3, 2, 6, 11, 300)
    policies = {"lead": make_policy("lead_from_ahead", "adversarial")}
    a = tasks.run_cell_sweep(cell, policies, presets, lanes=2)  # 6 games: 3 per lane
    assert laned == [1]
    b = tasks.run_cell_sweep(cell, policies, presets, lanes=None)
    assert laned == [1]
    for pa, pb in zip(a, b, strict=True):
        for f in ("game_time", "success", "captured"):
            np.testing.assert_array_equal(getattr(pa["lead"], f), getattr(pb["lead"], f))
