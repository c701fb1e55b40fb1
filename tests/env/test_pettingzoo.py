import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from lfg.env import PursuitEvasionEnv
from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.humans.task import TaskHumans


def test_passes_pettingzoo_parallel_api_test():
    parallel_api_test(PursuitEvasionEnv(), num_cycles=100)


def test_robot_only_env_with_simulated_humans_passes_too():
    env = PursuitEvasionEnv(GameConfig.for_task(4, 2), humans=TaskHumans())
    parallel_api_test(env, num_cycles=100)
    assert env.possible_agents == ["robot"]


def test_seeded_reset_is_reproducible_and_renders():
    env = PursuitEvasionEnv(render_mode="rgb_array")
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    img = env.render()
    assert img.shape == (500, 500, 3) and img.dtype == np.uint8


def test_capture_gives_shared_reward_and_terminates():
    c = GameConfig(n_humans=1, n_goals=1, capture_radius=500.0)
    env = PursuitEvasionEnv(c)
    env.reset(seed=0)
    _, rew, term, trunc, _ = env.step({"human_0": 0})
    assert rew == {"human_0": 1.0} and term["human_0"] and not trunc["human_0"]
    assert env.agents == []
    with pytest.raises(LfgError, match="reset"):
        env.step({"human_0": 0})


def test_bad_actions_are_rejected():
    env = PursuitEvasionEnv()
    env.reset(seed=0)
    with pytest.raises(LfgError, match="unknown agent"):
        env.step({"nobody": 1})
    with pytest.raises(LfgError, match="0..4"):
        env.step({"human_0": 9})
