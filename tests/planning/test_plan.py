"""The response-predicting sequence planner (`LFG_plan_*`): small shapes, deterministic."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from tiny_model import tiny_params

from lfg.errors import LfgError
from lfg.experiments.tasks import CellSpec, initial_conditions, run_cell
from lfg.game.actions import DOWN, RIGHT, STAY, UP
from lfg.game.config import GameConfig
from lfg.planning.objectives import Distract, GuideToGoal
from lfg.planning.plan_policy import PlanPolicy
from lfg.planning.plan_predict import ResponseModel, predict_responses
from lfg.planning.plan_search import best_sequence, macro_actions, macro_sequences
from lfg.planning.registry import make_policy, policy_names
from lfg.planning.task import TaskSpec

SMALL = {"horizon": 4, "segments": (2, 2), "replan_every": 2}


def _follower_prediction(robot_action: int) -> np.ndarray:
    """1 human that the graph has following the robot (agent 1), 1 goal far away."""
    c = GameConfig.for_task(3, 1)  # 2 humans + robot; human 1 ignores everything
    pos = jnp.array([[[200.0, 200.0], [400.0, 50.0], [200.0, 230.0]]])
    vel = jnp.zeros((1, 3, 2))
    leader = jnp.array([[2, -1, -1]])  # human 0 follows the robot
    goal = jnp.array([[-1, -1, -1]])
    goal_pos = jnp.array([[[480.0, 480.0]]])
    seq = jnp.full((1, 30), robot_action, jnp.int32)
    rm = ResponseModel(onset=False, theta_crowd=0.0)
    return np.asarray(
        predict_responses(pos, vel, leader, goal, goal_pos, jnp.ones((1, 1), bool), seq, c, rm)
    )


def test_a_follower_of_the_robot_turns_with_it():
    up, right = _follower_prediction(UP), _follower_prediction(RIGHT)
    assert up.shape == (30, 1, 1, 3, 2)
    # Robot walks up: the follower walks up behind it; robot walks right: it turns right.
    assert up[-1, 0, 0, 0, 1] - 200 > 20 and abs(up[-1, 0, 0, 0, 0] - 200) < 1
    assert right[-1, 0, 0, 0, 0] - 200 > 15
    # The robot moves at its speed along its actions.
    np.testing.assert_allclose(right[-1, 0, 0, 2], [350.0, 230.0])


def test_the_robot_becomes_a_predicted_leader_by_walking_on_ahead():
    c = GameConfig.for_task(2, 1)
    # A human walking right towards its goal, the robot 15 units ahead of it.
    pos = jnp.array([[[100.0, 100.0], [115.0, 100.0]]])
    vel = jnp.array([[[1.0, 0.0], [0.0, 0.0]]])
    leader, goal = jnp.array([[2, -1]]), jnp.array([[0, -1]])  # column 2 = goal 0
    goal_pos = jnp.array([[[400.0, 100.0]]])
    up = jnp.asarray(macro_actions("walk", 28, walk_period=2)[1:2])  # up every other step
    walk_up = jnp.concatenate([jnp.full((1, 2), RIGHT), up], axis=1)
    kw = dict(goal_pos=goal_pos, alive=jnp.ones((1, 1), bool), actions=walk_up, config=c)
    on = np.asarray(predict_responses(pos, vel, leader, goal, rm=ResponseModel(), **kw))
    off = np.asarray(predict_responses(pos, vel, leader, goal, rm=ResponseModel(onset=False), **kw))
    # With the onset surrogate the human turns up after the robot; without, it walks on.
    assert on[-1, 0, 0, 0, 1] > off[-1, 0, 0, 0, 1] + 5


def test_macro_sequences():
    walk = macro_actions("walk", 6, walk_period=3)
    np.testing.assert_array_equal(walk[1], [UP, STAY, STAY, UP, STAY, STAY])
    seqs = np.asarray(macro_sequences((2, 3), ("both", "walk")))
    assert seqs.shape == (9 * 5, 5) and (seqs[0] == STAY).all()
    assert len({tuple(s) for s in seqs}) == len(seqs)


def test_search_returns_the_best_sequence_on_a_hand_made_objective():
    seqs = macro_sequences((2, 4), ("both", "both"))
    # Value: steps right minus steps down, the same for 3 games but for a game-wise offset.
    value_fn = lambda s: (
        jnp.broadcast_to(  # noqa: E731
            ((s == RIGHT).sum(1) - 2.0 * (s == DOWN).sum(1))[:, None], (s.shape[0], 3)
        )
        + jnp.arange(3.0)
    )
    index, best, spread = best_sequence(value_fn, seqs)
    np.testing.assert_array_equal(np.asarray(best), np.full((3, 6), RIGHT))
    brute = np.argmax([float(value_fn(seqs)[i, 0]) for i in range(len(seqs))])
    assert (np.asarray(index) == brute).all()
    np.testing.assert_allclose(np.asarray(spread), 6.0 + 2.0 * 6.0)


def test_distract_has_both_terms():
    w = jnp.array([[0.0, 0.1, 0.6, 0.2, 0.1], [0.3, 0.0, 0.1, 0.5, 0.1], [0.2, 0.2, 0.0, 0.1, 0.5]])
    c = GameConfig.for_task(3, 2)
    task = TaskSpec("adversarial", jnp.asarray(-1), jnp.asarray(-1))
    i = jnp.asarray(0)
    assert float(Distract()(w, i, task, c)) == pytest.approx(0.6)
    assert float(Distract()(w, i, task, c, goal=jnp.asarray(0))) == pytest.approx(0.6 - 0.2)
    coop = TaskSpec("cooperative", jnp.asarray(1), jnp.asarray(-1))
    assert float(GuideToGoal()(w, i, coop, c)) == pytest.approx(0.6 + 0.5 + 0.1)


def _setup(kind="adversarial", n=4, m=2, games=3, seed=0):
    cell = CellSpec(kind, n, m, games, seed)
    state, task, key = initial_conditions(cell)
    return cell.config(), state, task, key


def test_same_key_same_result_and_no_retrace():
    config, state, task, key = _setup()
    policy = make_policy("LFG_plan_influential", "adversarial", tiny_params(), **SMALL)
    assert isinstance(policy, PlanPolicy)

    @eqx.debug.assert_max_traces(max_traces=1)
    def act(rs, state):
        return policy.act(key, rs, state, config)

    act = eqx.filter_jit(act)
    runs = []
    for _ in range(2):
        rs = policy.init(key, state, config, task)
        s, actions = state, []
        for _ in range(6):
            a, rs = act(rs, s)
            actions.append(np.asarray(a))
            moved = s.agent_pos.at[:, 1].add(1.0)
            s = eqx.tree_at(lambda q: (q.agent_pos, q.t), s, (moved, s.t + 1))
        runs.append(np.stack(actions))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert runs[0].min() >= 0 and runs[0].max() <= 4


def test_uses_no_hidden_state():
    config, state, task, key = _setup()
    policy = make_policy("LFG_plan_closest", "adversarial", tiny_params(), **SMALL)
    rs = policy.init(key, state, config, task)
    act = eqx.filter_jit(policy.act)  # one compile for both calls (op by op is slow)
    a0, _ = act(key, rs, state, config)
    # The game's bookkeeping that a robot does not use is randomised; the humans' own state
    # (targets, follow state, noise) is never passed to a robot policy at all.
    k1, k2 = jax.random.split(jax.random.key(7))
    noisy = eqx.tree_at(
        lambda q: (q.captured_at, q.first_captured),
        state,
        (
            jax.random.randint(k1, state.captured_at.shape, -1, 50),
            jax.random.randint(k2, state.first_captured.shape, -1, 2),
        ),
    )
    a1, _ = act(jax.random.key(99), rs, noisy, config)
    np.testing.assert_array_equal(np.asarray(a0), np.asarray(a1))


@pytest.mark.parametrize("kind", ["adversarial", "cooperative"])
def test_plays_a_tiny_game_by_name(kind):
    assert {"LFG_plan_closest", "LFG_plan_influential"} <= set(policy_names(kind))
    assert "LFG_plan_edge" in policy_names("edge")
    cell = CellSpec(kind, 3, 2, 2, 0, max_steps=12)
    pol = make_policy("LFG_plan_closest", kind, tiny_params(), **SMALL)
    out = run_cell(cell, {"p": pol})["p"]
    assert out.game_time.shape == (2,) and (out.game_time <= 12).all()


def test_bad_settings_are_named():
    with pytest.raises(LfgError, match="k"):
        make_policy("LFG_plan_closest", "adversarial", tiny_params(), horizon=5)
    with pytest.raises(LfgError, match="segments"):
        make_policy("LFG_plan_closest", "adversarial", tiny_params(), horizon=4, segments=(2, 1))
    with pytest.raises(LfgError, match="replan_every"):
        make_policy(
            "LFG_plan_closest", "adversarial", tiny_params(), **{**SMALL, "replan_every": 9}
        )


@pytest.mark.parametrize("kind", ["adversarial", "cooperative"])
def test_scoring_only_the_target_and_robot_rows_is_exact(kind):
    """`score_rows` (the default) gives the values of advancing every row of the model."""
    config, state, task, key = _setup(kind)
    fast = make_policy("LFG_plan_closest", kind, tiny_params(), horizon=4)
    full = make_policy("LFG_plan_closest", kind, tiny_params(), horizon=4, score_rows=False)
    rs = fast.init(key, state, config, task)
    pos = jnp.moveaxis(state.agent_pos, -1, 0)
    alive = jnp.moveaxis(state.goal_alive, -1, 0)
    goal_pos = jnp.moveaxis(state.goal_pos, -1, 0)
    graph = rs.graph
    update = eqx.filter_jit(lambda g, p: g.update(p, goal_alive=alive))
    for i in range(5):  # some history, so that the LSTM states are not zero
        graph = update(graph, pos + 3.0 * i)
    rs = eqx.tree_at(lambda s: s.graph, rs, graph)
    target = jnp.arange(pos.shape[0], dtype=jnp.int32) % config.n_humans
    args = (rs, fast.sequences, target, pos, alive, goal_pos)
    values = eqx.filter_jit(lambda pol, *a: pol.sequence_values(*a, config))
    np.testing.assert_allclose(
        np.asarray(values(fast, *args)), np.asarray(values(full, *args)), atol=1e-5
    )


def test_defaults_decide_every_step_over_the_held_actions():
    pol = make_policy("LFG_plan_closest", "cooperative", tiny_params(), horizon=4)
    assert pol.replan_every == 1 and pol.segment_lengths == (4,)
    seqs = np.asarray(pol.sequences)
    assert seqs.shape == (5, 4) and (seqs == np.arange(5)[:, None]).all()


def test_walks_follow_the_game_clock():
    """A walk re-chosen at every step still moves once every `walk_period` steps."""
    pol = make_policy("LFG_plan_closest", "adversarial", tiny_params(), horizon=4, macros=("walk",))
    first = [int(pol.sequences_at(jnp.asarray(t))[1, 0]) for t in range(10)]
    assert first == [UP, 0, 0, 0, 0, UP, 0, 0, 0, 0]
    np.testing.assert_array_equal(np.asarray(pol.sequences_at(jnp.asarray(3))[1]), [0, 0, UP, 0])
    off = make_policy(
        "LFG_plan_closest", "adversarial", tiny_params(), horizon=4, macros=("walk",),
        clock_walks=False,
    )  # fmt: skip
    assert int(off.sequences_at(jnp.asarray(3))[1, 0]) == UP
