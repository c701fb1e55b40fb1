"""The online graph equals the offline pipeline (whole-sequence scores, then pruning)."""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.graph import OnlineGraph, prune_greedy_numpy, ultimate_goal
from lfg.model import LeadershipModel
from lfg.model.network import ModelConfig, init_params


@pytest.fixture(scope="module")
def model():
    return LeadershipModel(init_params(ModelConfig(hidden=8), jax.random.PRNGKey(3)), {})


def _walks(rng, g, t, a):
    start = rng.uniform(100, 400, (g, 1, a, 2))
    return np.clip(start + rng.normal(0, 1.0, (g, t, a, 2)).cumsum(1), 0, 500).astype(np.float32)


def test_online_graph_matches_offline_scores_and_pruning(model):
    rng = np.random.default_rng(0)
    g, t, a, m = 3, 25, 3, 2
    pos = _walks(rng, g, t, a)
    goals = rng.uniform(50, 450, (g, m, 2)).astype(np.float32)
    offline = model.scores(agent_pos=pos, goal_pos=goals)  # (G, T, A, A + M)
    graph = OnlineGraph.start(model, goals, a)
    for step in range(t):
        graph = graph.update(pos[:, step])
        np.testing.assert_allclose(np.asarray(graph.w), offline[:, step], atol=2e-5)
        want = prune_greedy_numpy(np.asarray(graph.w, np.float64))
        np.testing.assert_array_equal(np.asarray(graph.leader), want)
        np.testing.assert_array_equal(np.asarray(graph.goal), ultimate_goal(want, a))
    assert int(graph.steps) == t
    infl = np.asarray(graph.influential)
    assert infl.shape == (g,) and ((infl >= -1) & (infl < a)).all()


def test_online_update_compiles_once(model):
    from lfg.graph import online

    rng = np.random.default_rng(1)
    pos = _walks(rng, 2, 4, 3)
    guarded = eqx.debug.assert_max_traces(online._update.__wrapped__, max_traces=1)
    fn = eqx.filter_jit(guarded)
    graph = OnlineGraph.start(model, rng.uniform(50, 450, (2, 2, 2)), 3)
    for s in range(4):
        present = np.ones((2, 3), bool)
        alive = np.ones((2, 2), bool)
        graph = fn(graph, jax.numpy.asarray(pos[:, s]), present, alive)


def test_online_graph_rejects_bad_shapes(model):
    graph = OnlineGraph.start(model, np.full((2, 2, 2), 100.0), 3)
    with pytest.raises(LfgError, match="agent_pos"):
        graph.update(np.zeros((2, 4, 2)))
    with pytest.raises(LfgError, match="goal_alive"):
        graph.update(np.zeros((2, 3, 2)), goal_alive=np.ones((2, 3), bool))
    with pytest.raises(LfgError, match="model"):
        OnlineGraph.start(object(), np.full((2, 2, 2), 100.0), 3)
