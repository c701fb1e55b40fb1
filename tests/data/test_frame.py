"""One frame for any scale and frame rate: spacing and speed come out as asked."""

from __future__ import annotations

from dataclasses import replace

import jax
import numpy as np
import pytest

from lfg.data.frame import Frame, game_scales, to_frame
from lfg.data.movement import movement_model
from lfg.data.movement.base import IntRange
from lfg.errors import LfgError


@pytest.fixture(scope="module")
def flocks():
    return movement_model(
        "delayed_following", n_agents=6, n_steps=120, present=IntRange(3, 6)
    ).simulate(jax.random.key(0), 3)


def test_every_game_gets_the_frames_spacing_and_speed(flocks):
    out = to_frame(flocks, Frame(spacing=10.0, speed=1.0))
    spacing, speed = game_scales(out)
    np.testing.assert_allclose(spacing, 10.0, rtol=0.1)
    np.testing.assert_allclose(speed, 1.0, rtol=0.1)
    assert out.meta["frame"]["spacing"] == 10.0 and len(out.meta["frame_games"]) == 3
    # Labels come along: each new step's label is one its agent had at a recorded step.
    for g in range(3):
        n = out.length[g]
        assert set(np.unique(out.leader[g, :n])) <= set(np.unique(flocks.leader[g]))


def test_the_frame_does_not_depend_on_the_datas_units(flocks):
    a = to_frame(flocks)
    b = to_frame(replace(flocks, agent_pos=flocks.agent_pos * np.float32(7.25) - 3))
    np.testing.assert_array_equal(a.length, b.length)
    np.testing.assert_allclose(a.agent_pos, b.agent_pos, atol=1e-3)
    np.testing.assert_array_equal(a.leader, b.leader)


def test_a_lower_frame_rate_gives_about_the_same_game(flocks):
    # Every second recorded step: the resampled game is as long and walks the same way.
    half = replace(
        flocks,
        agent_pos=flocks.agent_pos[:, ::2],
        agent_present=flocks.agent_present[:, ::2],
        goal_alive=flocks.goal_alive[:, ::2],
        leader=flocks.leader[:, ::2],
        action=flocks.action[:, ::2],
        length=(flocks.length + 1) // 2,
    )
    a, b = to_frame(flocks), to_frame(half)
    assert np.all(np.abs(a.length - b.length) <= 0.15 * a.length)


def test_data_without_a_spacing_or_a_speed_names_the_game(flocks):
    alone = flocks.agent_present.copy()
    alone[:, :, 1:] = False  # one agent in every game
    one = replace(flocks, agent_present=alone)
    with pytest.raises(LfgError, match="game 0: no spacing.*no two agents"):
        to_frame(one)
    with pytest.raises(LfgError, match="game 0: no spacing"):  # nothing left to keep
        to_frame(one, drop_undefined=True)
    frozen = np.broadcast_to(flocks.agent_pos[:, :1], flocks.agent_pos.shape)
    with pytest.raises(LfgError, match="game 0: nobody moves"):
        to_frame(replace(flocks, agent_pos=frozen))
    with pytest.raises(LfgError, match="max_steps"):
        to_frame(flocks, Frame(spacing=1000.0, max_steps=50))
    with pytest.raises(LfgError, match="spacing"):
        Frame(spacing=0.0)


def test_games_without_a_spacing_can_be_left_out(flocks):
    lone = flocks.agent_present.copy()
    lone[1, :, 1:] = False  # game 1: one agent only
    out = to_frame(replace(flocks, agent_present=lone), drop_undefined=True)
    assert out.n_games == 2 and out.meta["frame_dropped"] == [1]
    np.testing.assert_array_equal(out.agent_pos[1], to_frame(flocks).agent_pos[2, : out.n_steps])
