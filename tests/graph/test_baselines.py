"""Baseline scorers: the scores contract, causality, and what each one detects."""

from __future__ import annotations

import numpy as np
import pytest

from lfg.data.dataset import Dataset
from lfg.errors import LfgError
from lfg.graph.baselines import (
    baseline_scorers,
    candidate_mask,
    directional_correlation_scores,
    front_scores,
    heading_scores,
    nearest_scores,
    random_scores,
    validate_scores,
)


def make_ds(pos, present=None, goal_pos=None, alive=None, length=None, leader=None) -> Dataset:
    """A Dataset from positions (G, T, A, 2); the rest defaults to all present / alive."""
    pos = np.asarray(pos, np.float32)
    g, t, a = pos.shape[:3]
    goal_pos = np.asarray(goal_pos if goal_pos is not None else [[[0.0, 0.0]]] * g, np.float32)
    m = goal_pos.shape[1]
    return Dataset(
        agent_pos=pos,
        agent_present=np.ones((g, t, a), bool) if present is None else np.asarray(present),
        goal_pos=goal_pos,
        goal_alive=np.ones((g, t, m), bool) if alive is None else np.asarray(alive),
        leader=np.full((g, t, a), -1, np.int16) if leader is None else np.asarray(leader, np.int16),
        action=np.full((g, t, a), -1, np.int8),
        length=np.full(g, t, np.int32) if length is None else np.asarray(length, np.int32),
        game_id=np.arange(g, dtype=np.int64),
        is_robot=np.zeros(a, bool),
        meta={},
    )


def toy(seed: int = 0) -> Dataset:
    """3 games x 40 steps x 4 agents x 2 goals: random walks, absences, a captured goal."""
    rng = np.random.default_rng(seed)
    g, t, a = 3, 40, 4
    steps = rng.choice([[0, 1], [0, -1], [1, 0], [-1, 0]], size=(g, t, a))
    pos = 250 + rng.uniform(-100, 100, (g, 1, a, 2)) + np.cumsum(steps, axis=1)
    present = np.ones((g, t, a), bool)
    present[:, :10, 3] = False  # enters late
    present[:, 25:30, 3] = False  # leaves and comes back
    present[1, :, 2] = False  # never there in game 1
    alive = np.ones((g, t, 2), bool)
    alive[:, 30:, 1] = False  # goal 1 captured
    goals = rng.uniform(0, 500, (g, 2, 2))
    return make_ds(pos, present, goals, alive, length=[40, 35, 20])


SCORERS = sorted(baseline_scorers())


@pytest.mark.parametrize("name", SCORERS)
def test_scores_obey_contract(name):
    ds = toy()
    w = baseline_scorers()[name](ds)
    assert w.dtype == np.float32
    validate_scores(ds, w)
    # Absent followers: uniform over their candidates.
    mask = candidate_mask(ds)
    absent = ~ds.agent_present
    expect = mask / mask.sum(-1, keepdims=True)
    np.testing.assert_allclose(w[absent], expect[absent], atol=1e-6)
    # Captured goal and absent agents get exactly 0.
    assert (w[:, 30:, :, ds.n_agents + 1] == 0).all()
    assert (w[:, :10, :, 3] == 0).all()


@pytest.mark.parametrize("name", SCORERS)
def test_scores_are_causal(name):
    ds = toy()
    t0 = 22
    rng = np.random.default_rng(5)
    pos = ds.agent_pos.copy()
    pos[:, t0 + 1 :] += rng.normal(0, 30, pos[:, t0 + 1 :].shape).astype(np.float32)
    present = ds.agent_present.copy()
    present[:, t0 + 1 :] = rng.random(present[:, t0 + 1 :].shape) < 0.5
    alive = ds.goal_alive.copy()
    alive[:, t0 + 1 :, 0] = False
    fut = make_ds(pos, present, ds.goal_pos, alive, length=ds.length)
    fn = baseline_scorers()[name]
    np.testing.assert_allclose(fn(fut)[:, : t0 + 1], fn(ds)[:, : t0 + 1], atol=1e-5)


# The tests below reuse toy()'s shape (3, 40, 4 agents, 2 goals) and the default
# parameters, so the jitted kernels compile once for the whole file.


def scene(agent_pos: dict[int, np.ndarray], goal_pos) -> Dataset:
    """Game 0 of toy()'s shape with the given agents (others absent), goals as given."""
    t = 40
    pos = np.full((3, t, 4, 2), 250, np.float32)
    present = np.zeros((3, t, 4), bool)
    for i, p in agent_pos.items():
        pos[0, :, i] = p
        present[0, :, i] = True
    present[1:, :, 0] = True
    return make_ds(pos, present, np.broadcast_to(np.asarray(goal_pos, np.float32), (3, 2, 2)))


def test_row_without_candidates_is_uniform_over_goals():
    ds = scene({0: np.zeros((40, 2))}, [[0, 0], [9, 9]])
    ds.goal_alive[0, 30:] = False  # both goals captured, no other agent
    for fn in baseline_scorers().values():
        w = fn(ds)
        np.testing.assert_allclose(w[0, 30:, 0], [[0, 0, 0, 0, 0.5, 0.5]] * 10)
        validate_scores(ds, w)


def test_heading_picks_the_target_walked_to():
    # Agent 0 walks right towards goal 1; agent 1 walks down towards goal 0, away from 0.
    x = np.arange(40, dtype=np.float32)
    walk0 = np.stack([100 + x, np.full(40, 250)], -1)
    walk1 = np.stack([np.full(40, 100), 200 - x], -1)
    ds = scene({0: walk0, 1: walk1}, [[100, 20], [480, 250]])
    w = heading_scores(ds)
    assert (w[0, 12:, 0].argmax(-1) == 4 + 1).all()
    assert (w[0, 12:, 1].argmax(-1) == 4 + 0).all()
    # Standing still: only the distance term is left, the nearest candidate wins.
    still = scene({0: np.tile(walk0[:1], (40, 1)), 1: walk1}, [[100, 240], [480, 250]])
    assert (heading_scores(still)[0, :, 0].argmax(-1) == 4).all()
    assert (nearest_scores(still)[0, :, 0].argmax(-1) == 4).all()


def test_directional_correlation_finds_the_delayed_copier():
    # Agent 1 repeats agent 0's steps 3 steps later, far away; agent 2 walks on its own.
    rng = np.random.default_rng(1)
    t, lag = 40, 3
    dirs = np.array([[0, 1], [1, 0], [0, -1], [-1, 0]], np.float32)
    s0 = dirs[rng.integers(0, 4, t)]
    s1 = np.concatenate([np.zeros((lag, 2), np.float32), s0[:-lag]])
    s2 = dirs[rng.integers(0, 4, t)]
    walks = {i: np.cumsum(s, 0) + o for i, (s, o) in enumerate(((s0, 100), (s1, 300), (s2, 200)))}
    ds = scene(walks, [[250, 1e4], [-1e4, 250]])
    w = directional_correlation_scores(ds)
    late = w[0, 20:]
    assert (late[:, 1].argmax(-1) == 0).all()  # 1 follows 0
    assert (late[:, 1, 0] > 0.5).all()
    assert late[:, 0, 1].max() < 0.1  # 0 does not follow 1: no peak at a positive delay


def test_random_scores_do_not_depend_on_batching():
    ds = toy()
    whole = random_scores(ds, seed=3)
    np.testing.assert_array_equal(random_scores(ds.select([1]), seed=3)[0], whole[1])
    assert not np.array_equal(random_scores(ds, seed=4), whole)
    flat = random_scores(ds, jitter=0.0)
    mask = candidate_mask(ds)
    np.testing.assert_allclose(flat, mask / mask.sum(-1, keepdims=True), atol=1e-6)


def test_bad_input_is_an_lfg_error():
    ds = toy()
    with pytest.raises(LfgError, match="window"):
        heading_scores(ds, window=0)
    with pytest.raises(LfgError, match="max_lag"):
        directional_correlation_scores(ds, max_lag=1.5)
    with pytest.raises(LfgError, match="jitter"):
        random_scores(ds, jitter=2)
    with pytest.raises(LfgError, match="ds"):
        heading_scores("not a dataset")
    w = random_scores(ds)
    with pytest.raises(LfgError, match="shape"):
        validate_scores(ds, w[:, :-1])
    bad = w.copy()
    bad[0, 0, 0, 0] = 0.1
    with pytest.raises(LfgError, match=r"w\[i, i\]"):
        validate_scores(ds, bad)
    bad = w.copy()
    bad[0, 5, 0, 3] = 0.5  # agent 3 is absent before t = 10
    with pytest.raises(LfgError, match="absent agent"):
        validate_scores(ds, bad)
    bad = w.copy()
    bad[0, 12, 0] *= 2
    with pytest.raises(LfgError, match="sum to 1"):
        validate_scores(ds, bad)


def test_front_follows_the_front_of_the_group_which_leads_itself_without_goals():
    # A column walking right, 2 apart: agent 2 in front, then 0, then 1; agent 3 walks
    # left far away (a group of its own, nobody ahead of it).
    x = np.arange(40, dtype=np.float32)[:, None]
    pos = np.zeros((3, 40, 4, 2), np.float32)
    for i, lead in ((2, 4.0), (0, 2.0), (1, 0.0)):
        pos[:, :, i] = np.concatenate([100 + lead + x, np.full((40, 1), 250)], -1)
    pos[:, :, 3] = np.concatenate([400 - x, np.full((40, 1), 100)], -1)
    ds = make_ds(pos, goal_pos=np.zeros((3, 0, 2)))
    w = front_scores(ds)
    validate_scores(ds, w)
    t = 20
    assert w[0, t, 1].argmax() == 2 and w[0, t, 0].argmax() == 2
    assert w[0, t, 1, 2] > w[0, t, 1, 0]  # the front one rather than the one just ahead
    assert (w[0, t, 2] == 0).all() and (w[0, t, 3] == 0).all()  # fronts lead themselves
    # With goals, the front heads for the goal it walks to.
    goals = np.broadcast_to(np.array([[500.0, 250.0], [0.0, 0.0]], np.float32), (3, 2, 2))
    w = front_scores(make_ds(pos, goal_pos=goals))
    assert w[0, t, 2].argmax() == 4 and w[0, t, 1].argmax() == 2


def test_front_settings_name_the_field():
    for kw, field in ((dict(window=0), "window"), (dict(reach=-1.0), "reach")):
        with pytest.raises(LfgError, match=field):
            front_scores(toy(), **kw)
