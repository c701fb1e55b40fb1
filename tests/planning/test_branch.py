"""Planners behind one `BranchRobot` play exactly their own games, on one compiled game."""

from __future__ import annotations

import numpy as np
from tiny_model import tiny_params

from lfg.experiments.tasks import CellSpec, _playable, initial_conditions
from lfg.game.lanes import lane_period
from lfg.game.rollout import play
from lfg.humans.presets import load_humans
from lfg.planning.branch import BranchRobot, branch_robots, same_structure
from lfg.planning.registry import make_policy


def _policies():
    model = tiny_params()
    return [
        make_policy("LFG_closest_pursuer", "adversarial", model),
        make_policy("LFG_plan_closest", "adversarial", model, horizon=4, segments=(2, 2)),
        make_policy("LFG_influential_pursuer", "adversarial", model),
        make_policy("lead_from_ahead", "adversarial"),
    ]


def test_one_slot_per_compiled_structure_and_one_structure_for_all():
    pols = _policies()
    assert same_structure(pols[0], pols[2])  # the LFG rows differ in traced fields only
    assert not same_structure(pols[0], pols[1]) and not same_structure(pols[1], pols[3])
    robots = branch_robots(pols)
    assert [int(r.choice) for r in robots] == [0, 1, 0, 2]
    assert all(len(r.policies) == 3 for r in robots)
    assert robots[2].policies[0] is pols[2] and robots[0].policies[0] is pols[0]
    assert all(same_structure(robots[0], r) for r in robots[1:])  # one compilation
    assert branch_robots([pols[0], pols[2]]) == [pols[0], pols[2]]  # already one


def test_each_policy_plays_its_own_games_behind_the_branch():
    cell = CellSpec("adversarial", 4, 2, 4, 5, 200)
    preset = load_humans(None)
    humans, config = preset.humans, preset.game(cell.config())
    state, task, key = initial_conditions(cell)
    pols = _policies()
    for alone, robot in zip(pols, branch_robots(pols), strict=True):
        want = play(key, state, config, humans, alone, task=task)
        got = play(key, state, config, humans, robot, task=task)
        for f in ("agent_pos", "action", "length"):
            np.testing.assert_array_equal(np.asarray(getattr(got, f)), np.asarray(getattr(want, f)))


def test_a_job_puts_scripted_robots_behind_a_branch_and_baselines_behind_a_switch():
    names = ["random", "lead_from_ahead", "to_one_pursuer", "wander"]
    out = _playable("adversarial", [(n, None) for n in names], None, 20)
    assert isinstance(out[1], BranchRobot) and out[1].policies == out[3].policies
    assert not isinstance(out[0], BranchRobot) and lane_period(out[0]) is None  # random
    # wander's waypoints are drawn while it plays: the branch cannot play in lanes.
    assert lane_period(out[1]) is None
