"""Walking statistics measured the same way on real and simulated people."""

import numpy as np
import pytest

from lfg.data.pedestrians import (
    HumanScale,
    Tracks,
    pair_samples,
    tracks_from_scene,
    tracks_from_trajectory,
    turn_samples,
)
from lfg.data.scenes import SCENES, scene_dir, scenes_dir
from lfg.errors import LfgError


def test_the_human_scale_is_a_walk_of_1_3_m_s_at_15_steps_a_second():
    s = HumanScale()
    assert s.metres_per_unit == pytest.approx(1.3 / 15)
    assert s.units(s.metres(23.1)) == pytest.approx(23.1)
    assert s.metres(6.0) == pytest.approx(0.52)  # the default contact distance


def test_shipped_scenes_read_as_tracks_with_groups():
    assert sorted(p.name for p in scenes_dir().iterdir() if p.is_dir()) == sorted(SCENES)
    tr = tracks_from_scene(scene_dir("zara01"))
    assert tr.pos.ndim == 3 and tr.pos.shape[2] == 2 and tr.dt == 0.4
    assert (tr.group >= 0).sum() > 10
    present = ~np.isnan(tr.pos[..., 0])
    assert present.any(axis=0).all()  # every person appears
    with pytest.raises(LfgError, match="scene"):
        scene_dir("nowhere")


def two_walkers(offset, heading_b, n=40, dt=0.4, speed=1.3):
    """A walks right at `speed`; B starts at `offset` from A and walks along `heading_b`."""
    t = np.arange(n)[:, None] * dt
    a = np.hstack([speed * t, 0 * t])
    b = np.asarray(offset) + speed * t * np.asarray(heading_b)
    return np.stack([a, b], axis=1)


def test_pairs_keep_only_agents_ahead_and_not_coming_back():
    ahead = Tracks(two_walkers([1.5, 0.0], [1.0, 0.0]), 0.4, group=np.array([0, 0]))
    ps = pair_samples(ahead)
    assert len(ps.dist) > 30 and ps.together.all()
    assert np.allclose(ps.dist, 1.5) and np.allclose(ps.align, 1.0)
    # B coming head-on towards A: never a candidate leader of A (and A is behind B).
    head_on = Tracks(two_walkers([8.0, 0.0], [-1.0, 0.0], n=10), 0.4)
    assert len(pair_samples(head_on).dist) == 0


def test_turns_are_signed_and_neighbours_pull_towards_their_heading():
    n, dt = 30, 0.4
    t = np.arange(n) * dt
    # A walks right, then bends left (counter-clockwise); B walks up-right beside it.
    ang = np.where(t > 4, 0.3 * (t - 4), 0.0)
    step = 1.3 * dt * np.stack([np.cos(ang), np.sin(ang)], 1)
    a = np.cumsum(step, axis=0)
    b = a + [0.0, 2.0]
    b = b + np.stack([0 * t, 0.5 * t], 1)
    ts = turn_samples(Tracks(np.stack([a, b], 1), dt))
    assert (ts.turn[: len(ts.turn) // 2] >= -1e-9).all()
    assert ts.turn.max() > 0.3
    # Sample 0 is A with neighbour B (heading to A's left), sample 1 is B with A (to its right).
    assert ts.seg[0] == 0 and ts.sin_rel[0] > 0 and ts.sin_rel[1] < 0
    assert ts.pull(2.0).shape == ts.turn.shape


def test_simulated_games_convert_to_metres_and_mark_followers():
    agent_pos = np.zeros((13, 2, 2, 1))
    agent_pos[:, 0, 0, 0] = np.arange(13)  # 1 unit a step
    agent_pos[:, 1, 0, 0] = np.arange(13) - 5
    leader = np.full((13, 2, 1), 3)
    leader[:, 1] = 0  # agent 1 follows agent 0
    (tr,) = tracks_from_trajectory(agent_pos, np.array([13]), leader, every=6)
    assert tr.pos.shape == (3, 2, 2) and tr.dt == pytest.approx(0.4)
    assert tr.pos[1, 0, 0] == pytest.approx(6 * 1.3 / 15)
    assert tr.together(np.array([0]), np.array([0]), np.array([1]))[0]
    assert tr.leader[0, 0] == -1  # a goal column is nobody


def test_people_walking_together_share_their_exit_more_than_strangers():
    from lfg.data.pedestrians import exit_agreement

    e = exit_agreement(tracks_from_scene(scene_dir("zara01")))
    assert e["n_together"] > 20 and e["n_strangers"] > 20
    assert e["together"] > e["strangers"]
