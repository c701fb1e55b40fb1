"""The random-waypoint robot (`wander`)."""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.experiments.tasks import CellSpec, initial_conditions
from lfg.game.rollout import play
from lfg.humans.presets import load_humans
from lfg.planning.registry import make_policy, policy_names
from lfg.planning.wander import WanderRobot


def _start(kind="adversarial", games=3, seed=5, steps=90):
    """A cell's start states, task, play key, default humans and their game settings."""
    cell = CellSpec(kind, 3, 2, games, seed, steps)
    state, task, key = initial_conditions(cell)
    preset = load_humans(None)
    return state, task, key, preset, preset.game(cell.config())


def _games(policy):
    state, task, key, preset, config = _start()
    return play(key, state, config, preset.humans, policy, task=task), config


def test_it_heads_for_its_waypoint_and_draws_a_new_one_on_schedule():
    state, task, key, _, config = _start()
    pol = WanderRobot(seed=3, every=40)
    rs = pol.init(key, state, config, task)
    assert rs.aim.shape == (2, 3)
    assert (np.asarray(rs.aim) >= 0).all() and (np.asarray(rs.aim) <= config.canvas).all()
    tr, _ = _games(pol)
    robot = np.asarray(tr.agent_pos)[:, config.robot_index]  # (T, 2, G)
    # Until the first new waypoint it closes in on the first one every step it moves.
    gap = np.abs(robot[:40] - np.asarray(rs.aim)[None]).max(axis=1)
    assert (np.diff(gap, axis=0) <= 1e-4).all()
    # The same seed plays the same games; another seed other ones.
    again, _ = _games(WanderRobot(seed=3, every=40))
    other, _ = _games(WanderRobot(seed=4, every=40))
    assert np.array_equal(np.asarray(tr.agent_pos), np.asarray(again.agent_pos))
    assert not np.array_equal(np.asarray(tr.agent_pos), np.asarray(other.agent_pos))


def test_it_is_registered_for_every_task_and_refuses_bad_settings():
    for kind in ("adversarial", "cooperative", "edge"):
        assert "wander" in policy_names(kind)
    assert make_policy("wander", "adversarial", every=10) == WanderRobot(every=10)
    for bad in ({"every": 0}, {"every": 2.5}, {"seed": "x"}):
        with pytest.raises(LfgError) as e:
            WanderRobot(**bad)
        assert e.value.field == next(iter(bad))


def test_act_compiles_once_for_a_batch():
    state, task, key, _, config = _start("cooperative", 4, 9, 50)
    pol = WanderRobot(seed=1, every=5)
    rs = pol.init(key, state, config, task)

    @eqx.debug.assert_max_traces(max_traces=1)
    def act(rs, state):
        return pol.act(key, rs, state, config)

    jitted = jax.jit(act)
    for _ in range(3):
        a, rs = jitted(rs, state)
    assert a.shape == (4,) and a.dtype == np.int32


def test_wanderers_of_any_seed_and_period_share_one_program_and_act_as_compiled_in():
    from lfg.game.params import structure, traced

    state, task, key, _, config = _start("cooperative", 4, 9, 50)
    robots = [WanderRobot(seed=s, every=e) for s, e in ((1, 5), (2, 5), (7, 3))]
    assert len({structure(r) for r in robots}) == 1  # seed and period are parameters

    @eqx.debug.assert_max_traces(max_traces=1)
    def act(robot, rs, state):
        return robot.act(key, rs, state, config)

    jitted = jax.jit(act)
    for robot in robots:
        rs = robot.init(key, state, config, task)
        for t in (0, 3, 5, 6, 15):
            s = eqx.tree_at(lambda x: x.t, state, state.t + t)
            a, out = jitted(traced(robot), rs, s)
            a0, out0 = robot.act(key, rs, s, config)  # seed and period compiled in
            assert np.array_equal(np.asarray(a), np.asarray(a0)), (robot, t)
            np.testing.assert_array_equal(np.asarray(out.aim), np.asarray(out0.aim))
