"""The Eq. 2 planner holds the real game's `OnlineGraph`: same graph, same (pinned) play."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from tiny_model import tiny_params

from lfg.experiments.tasks import CellSpec, initial_conditions
from lfg.game.core import step
from lfg.graph import (
    OnlineGraph,
    most_influential_leader_unchecked,
    prune_greedy_unchecked,
    ultimate_goal_unchecked,
)
from lfg.humans.task import TaskHumans
from lfg.model import LeadershipModel
from lfg.model.checkpoint import load_model
from lfg.models import shipped_model_path
from lfg.planning.lfg_policy import lfg_pursuer

# Robot actions and targets (game x step) and the final greedy G* of a 15-step
# cooperative game (4 players, 3 goals, 3 games) with the shipped 3p model, as the planner
# played them before it held an `OnlineGraph` (`rs.stream`, `rs.w` of its own).
PINNED = {
    "closest": (
        {},
        [[4] * 5 + [3] * 5 + [4] * 5, [2] * 5 + [1] * 5 + [2] * 5, [2] * 5 + [1] * 5 + [2] * 5],
        [[1] * 15, [2] * 15, [1] * 15],
        [[4, 4, 4, 6], [3, 3, 3, 4], [3, 3, 6, 5]],
    ),
    "influential": (
        {},
        [
            [1, 1, 1, 1, 1, 1, 1, 3, 3, 1, 4, 4, 4, 4, 4],
            [2] * 5 + [1] * 5 + [2] * 5,
            [1, 1, 1, 1, 1, 2, 2, 2, 0, 4, 4, 4, 4, 4, 4],
        ],
        [[2] * 10 + [1] * 5, [0] * 10 + [2] * 5, [0] * 10 + [2] * 5],
        [[4, 4, 4, 2], [3, 3, 3, 4], [1, 5, 6, 5]],
    ),
    "influential_ablation": (
        {"flat": 0.0, "no_followers": "closest"},
        [[0] * 5 + [1] + [0] * 9, [0] * 9 + [1] + [0] * 5, [0] * 8 + [1] + [0] * 6],
        [[1] * 15, [2] * 15, [1] * 15],
        [[4, 4, 4, 4], [3, 3, 3, 4], [3, 3, 6, 5]],
    ),
}
# w[g, 0] after the last step, per variant (float32, printed to 6 digits).
PINNED_W0 = {
    "closest": [0.0, 0.003682, 0.195527, 0.167738, 0.537069, 0.002821, 0.093162],
    "influential": [0.0, 0.004266, 0.226535, 0.035756, 0.622238, 0.003269, 0.107936],
    "influential_ablation": [0.0, 0.004192, 0.222617, 0.052431, 0.611478, 0.003212, 0.10607],
}


def test_planner_play_is_pinned():
    model = load_model(shipped_model_path("3p"))
    cell = CellSpec("cooperative", 4, 3, 3, seed=4)
    c = cell.config()
    state0, task, key = initial_conditions(cell)
    humans = TaskHumans()

    @eqx.filter_jit
    def run(pol):
        # The variants differ in traced arrays only: one compilation for all three.
        rs = pol.init(None, state0, c, task)
        hs = humans.init(key, state0, c)

        def one(carry, k):
            state, hs, rs = carry
            a, hs = humans.act(k, hs, state, c)
            ra, rs = pol.act(None, rs, state, c)
            return (step(state, jnp.concatenate([a, ra[None]]), c), hs, rs), (ra, rs.target)

        carry, (acts, targets) = jax.lax.scan(one, (state0, hs, rs), jax.random.split(key, 15))
        return acts.T, targets.T, carry[2]

    for name, (kw, want_acts, want_targets, want_leader) in PINNED.items():
        target = name.split("_")[0]
        acts, targets, rs = run(lfg_pursuer(model, target, "cooperative", horizon=5, **kw))
        np.testing.assert_array_equal(np.asarray(acts), want_acts, err_msg=name)
        np.testing.assert_array_equal(np.asarray(targets), want_targets, err_msg=name)
        np.testing.assert_array_equal(np.asarray(rs.graph.leader), want_leader, err_msg=name)
        # Printed to 6 digits (5e-7) plus the spread of the model's scores between
        # instruction sets (2.1e-6 measured in test_plan_regression.py).
        np.testing.assert_allclose(np.asarray(rs.w[0, 0]), PINNED_W0[name], atol=2e-5)


def test_the_planner_state_is_the_real_games_online_graph():
    params = tiny_params()
    cell = CellSpec("adversarial", 3, 2, 4, seed=3)
    c = cell.config()
    state0, task, key = initial_conditions(cell)
    pol = lfg_pursuer(params, "influential", "adversarial", horizon=4)
    goals = jnp.moveaxis(state0.goal_pos, -1, 0)
    graph0 = OnlineGraph.start(LeadershipModel(params, {}), goals, c.n_agents)
    humans = TaskHumans()
    fields = ("w", "leader", "goal", "influential", "steps")

    @eqx.filter_jit
    def run(pol, graph0):
        def one(carry, k):
            state, hs, rs, graph = carry
            pos, alive = (jnp.moveaxis(x, -1, 0) for x in (state.agent_pos, state.goal_alive))
            graph = graph.update(pos, goal_alive=alive)
            a, hs = humans.act(k, hs, state, c)
            ra, rs = pol.act(None, rs, state, c)
            same = [(getattr(rs.graph, f) == getattr(graph, f)).all() for f in fields]
            state = step(state, jnp.concatenate([a, ra[None]]), c)
            return (state, hs, rs, graph), jnp.stack(same)

        carry = (state0, humans.init(key, state0, c), pol.init(None, state0, c, task), graph0)
        carry, same = jax.lax.scan(one, carry, jax.random.split(key, 6))
        return same, carry[2]

    same, rs = run(pol, graph0)
    assert np.asarray(same).all(), np.asarray(same)
    assert rs.stream is rs.graph.stream and rs.w is rs.graph.w
    assert int(rs.graph.steps) == 6 and rs.target.shape == (4,)
    assert (np.asarray(rs.graph.leader) >= 0).all()


@pytest.mark.parametrize("seed", [0, 1])
def test_constrained_most_influential_matches_inference(seed):
    g, a, m = 300, 5, 3
    raw = jax.random.uniform(jax.random.key(seed), (g, a, a + m)) ** 4
    w = raw * (1 - jnp.eye(a, a + m))  # no self-edge
    w = w / w.sum(-1, keepdims=True)
    leader = prune_greedy_unchecked(w)
    goal = ultimate_goal_unchecked(leader, a)
    best = most_influential_leader_unchecked(leader, a, w=w)
    graph = OnlineGraph(None, None, w, leader, goal, best, jnp.asarray(1))
    np.testing.assert_array_equal(graph.most_influential(), graph.influential)
    rng = np.random.default_rng(seed)
    g_star = jnp.asarray(rng.integers(-1, m, (g, 1)), jnp.int32)
    mask = jnp.asarray(rng.random((g, a)) < 0.2)
    for min_f in (0, 1, 2):
        got = graph.most_influential(g_star, mask, jnp.asarray(min_f))
        want = most_influential_leader_unchecked(
            leader, a, exclude_goal=g_star, exclude_mask=mask, w=w, min_followers=min_f
        )
        np.testing.assert_array_equal(got, want)
    # The exclusions matter in these draws (the test would catch one ignored).
    assert (np.asarray(graph.most_influential(g_star)) != np.asarray(best)).any()
    assert (np.asarray(graph.most_influential(exclude_mask=mask)) != np.asarray(best)).any()


def test_from_params_starts_the_graph_start_starts():
    params = tiny_params()
    goals = np.full((2, 3, 2), 120.0, np.float32)
    a = OnlineGraph.from_params(params, jnp.asarray(goals), 4)
    b = OnlineGraph.start(LeadershipModel(params, {}), goals, 4)
    la, ta = jax.tree.flatten(a)
    lb, tb = jax.tree.flatten(b)
    assert ta == tb
    for x, y in zip(la, lb, strict=True):
        np.testing.assert_array_equal(x, y)
