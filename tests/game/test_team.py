"""`team_step`: the one team step that rollouts, lanes, the web, PettingZoo and the
simulator benchmark all play through, with one rule for splitting keys."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lfg.bench.sim import _run as bench_run
from lfg.env import PursuitEvasionEnv
from lfg.errors import LfgError
from lfg.game import GameConfig, reset_batch, team_step
from lfg.game.rollout import play_chunk
from lfg.game.task import free_task
from lfg.humans.assigned import AssignedLeaderHumans, AssignedState
from lfg.humans.presets import load_humans
from lfg.planning.baselines import ToFarthestGoal
from lfg.web.stepping import advance

N_STEPS = 12


def _same(a, b, what=""):
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        if jnp.issubdtype(x.dtype, jax.dtypes.prng_key):
            x, y = jax.random.key_data(x), jax.random.key_data(y)
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=what)


def _setup(games: int = 3, robot: bool = True):
    config = GameConfig(n_humans=3, n_goals=2, has_robot=robot, max_steps=200)
    state = reset_batch(jax.random.key(0), config, games)
    humans = load_humans(None).humans
    hstate = humans.init(jax.random.key(1), state, config)
    pol = ToFarthestGoal() if robot else None
    rstate = pol.init(jax.random.key(2), state, config, free_task(state.t.shape)) if robot else None
    return config, state, humans, hstate, pol, rstate


_step = eqx.filter_jit(team_step)


def _loop(key, state, hstate, rstate, humans, robot, config, n=N_STEPS, **kw):
    acts = []
    for _ in range(n):
        ts = _step(key, state, hstate, rstate, humans, robot, config, **kw)
        key, state, hstate, rstate = ts.key, ts.state, ts.hstate, ts.rstate
        acts.append(ts.action)
    return key, state, hstate, rstate, jnp.stack(acts)


def test_the_key_rule_is_next_humans_robot():
    config, state, humans, hstate, pol, rstate = _setup()
    key = jax.random.key(9)
    ts = team_step(key, state, hstate, rstate, humans, pol, config)
    k_next, kh, kr = jax.random.split(key, 3)
    _same(ts.key, k_next)
    want_h, _ = humans.act(kh, hstate, state, config)
    want_r, _ = pol.act(kr, rstate, state, config)
    np.testing.assert_array_equal(np.asarray(ts.action[:3]), np.asarray(want_h))
    np.testing.assert_array_equal(np.asarray(ts.action[3]), np.asarray(want_r))
    assert ts.action.shape == (4, 3) and ts.action.dtype == jnp.int32
    assert ts.leader.shape == (4, 3) and (np.asarray(ts.leader[3]) == -1).all()


def test_a_rollout_chunk_is_team_steps():
    config, state, humans, hstate, pol, rstate = _setup()
    key = jax.random.key(4)
    k1, s1, h1, r1, rec = play_chunk(key, state, hstate, rstate, humans, pol, config, N_STEPS)
    k2, s2, h2, r2, acts = _loop(key, state, hstate, rstate, humans, pol, config)
    _same((k1, s1, h1, r1), (k2, s2, h2, r2))
    # Records mark a finished game's actions -1; no game ends this soon.
    assert not np.asarray(s1.done).any()
    np.testing.assert_array_equal(np.asarray(rec[1]), np.asarray(acts))


def test_people_who_act_as_the_model_would_leave_the_game_as_the_model_plays_it():
    config, state, humans, hstate, pol, rstate = _setup()
    key = jax.random.key(3)
    alone = team_step(key, state, hstate, rstate, humans, pol, config)
    people = alone.action[:2]
    mixed = team_step(key, state, hstate, rstate, humans, pol, config, people=people)
    _same((alone.key, alone.state, alone.action), (mixed.key, mixed.state, mixed.action))
    lead = np.asarray(mixed.leader)
    assert (lead[:2] == -1).all() and (lead[3] == -1).all()
    np.testing.assert_array_equal(lead[2], np.asarray(alone.leader[2]))


def test_the_web_steps_a_live_game_as_team_step():
    config, state, humans, hstate, pol, rstate = _setup(games=1)
    key = jax.random.key(5)
    people = jnp.asarray([[1], [3]], jnp.int32)
    k, s, h, r, _ = key, state, hstate, rstate, None
    for _ in range(4):
        k, s, h, r, _ = advance(k, s, h, r, people, humans, pol, config, 2)
    want = _loop(key, state, hstate, rstate, humans, pol, config, n=4, people=people)
    _same((k, s, h, r), want[:4])


def test_pettingzoo_steps_as_team_step_with_the_callers_robot_actions():
    config = GameConfig.for_task(3, 2)
    humans = load_humans(None).humans
    env = PursuitEvasionEnv(config, humans=humans)
    env.reset(seed=6)
    key, state, hstate = env._key, env._state, env._hstate
    robot_moves = [1, 1, 2, 4, 0, 3]
    for a in robot_moves:
        env.step({"robot": a})
    for a in robot_moves:
        ts = _step(key, state, hstate, None, humans, None, config, robot_action=jnp.asarray(a))
        key, state, hstate = ts.key, ts.state, ts.hstate
    _same((env._key, env._state, env._hstate), (key, state, hstate))


def test_the_simulator_benchmark_plays_team_steps():
    config = GameConfig(n_humans=4, n_goals=2, max_steps=10**9)
    state = reset_batch(jax.random.key(0), config, 5)
    humans = AssignedLeaderHumans()
    hstate = AssignedState(jnp.asarray([[4, 5, 0, 4, 5]] * 4, jnp.int32))
    key = jax.random.key(7)
    final, _ = bench_run(key, state, hstate, humans, config, N_STEPS)
    want = _loop(key, state, hstate, None, humans, None, config)
    _same(final, want[1])


def test_one_compile_serves_every_key_and_state():
    config, state, humans, hstate, pol, rstate = _setup()

    @eqx.debug.assert_max_traces(max_traces=1)
    def traced(key, state, hstate, rstate):
        return team_step(key, state, hstate, rstate, humans, pol, config)

    fn = jax.jit(traced)
    ts = fn(jax.random.key(0), state, hstate, rstate)
    fn(ts.key, ts.state, ts.hstate, ts.rstate)
    fn(jax.random.key(1), state, hstate, rstate)


def test_a_slot_with_nobody_to_act_for_it_is_an_error_naming_it():
    config, state, humans, hstate, pol, rstate = _setup()
    key = jax.random.key(0)
    with pytest.raises(LfgError, match="people.*4 people.*3 humans"):
        team_step(key, state, hstate, rstate, humans, pol, config, people=jnp.zeros((4, 3)))
    with pytest.raises(LfgError, match="humans.*1 humans have no model"):
        team_step(key, state, None, rstate, None, pol, config, people=jnp.zeros((2, 3)))
    with pytest.raises(LfgError, match="robot.*neither a policy nor an action"):
        team_step(key, state, hstate, None, humans, None, config)
