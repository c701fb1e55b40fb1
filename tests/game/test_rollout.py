"""`play`'s start (`play_start`): the key split, the defaults and the missing-robot error."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.core import reset_batch
from lfg.game.rollout import play, play_start
from lfg.humans.presets import load_humans


def _setup(robot: bool = False):
    config = GameConfig(n_humans=3, n_goals=2, has_robot=robot, max_steps=40)
    return config, reset_batch(jax.random.key(0), config, 4), load_humans(None).humans


def test_play_start_splits_the_key_and_inits_the_humans_from_the_first_part():
    config, state, humans = _setup()
    key = jax.random.key(5)
    start = play_start(key, state, config, humans)
    kh, kr, k = jax.random.split(key, 3)
    for got, want in ((start.kh, kh), (start.kr, kr), (start.key, k)):
        np.testing.assert_array_equal(jax.random.key_data(got), jax.random.key_data(want))
    want_h = humans.init(kh, state, config)
    for a, b in zip(jax.tree.leaves(start.hstate), jax.tree.leaves(want_h), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert start.rstate is None
    assert start.task.kind == "free"
    assert start.task.optimal_goal.shape == state.t.shape  # one per game


def test_play_from_its_own_start_memories_is_play_with_the_defaults():
    config, state, humans = _setup()
    key = jax.random.key(2)
    start = play_start(key, state, config, humans)
    a = play(key, state, config, humans).final
    b = play(key, state, config, humans, hstate=start.hstate).final
    np.testing.assert_array_equal(np.asarray(a.agent_pos), np.asarray(b.agent_pos))


def test_a_robot_game_without_a_policy_is_refused():
    config, state, humans = _setup(robot=True)
    with pytest.raises(LfgError, match="robot.*no robot policy"):
        play_start(jax.random.key(0), state, config, humans)
    with pytest.raises(LfgError, match="robot.*no robot policy"):
        play(jax.random.key(0), state, config, humans)
