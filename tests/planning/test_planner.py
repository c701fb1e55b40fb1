import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from tiny_model import tiny_params

from lfg.errors import LfgError
from lfg.experiments.tasks import CellSpec, initial_conditions
from lfg.game.config import GameConfig
from lfg.game.core import N_ACTIONS, step
from lfg.humans.task import TaskHumans
from lfg.model import streaming
from lfg.planning.lfg_policy import LFGPolicy, PlannerState, predict_positions
from lfg.planning.objectives import FollowRobot, LeadToGoal, MakeFollow, RemoveEdge, score
from lfg.planning.registry import make_policy
from lfg.planning.task import TaskSpec


def test_objectives_on_hand_built_scores():
    # 3 agents (robot = 2), 2 goals; rows sum to one, w[i, i] = 0.
    w = jnp.array(
        [
            [0.0, 0.1, 0.6, 0.2, 0.1],
            [0.3, 0.0, 0.1, 0.5, 0.1],
            [0.2, 0.2, 0.0, 0.1, 0.5],
        ]
    )
    c = GameConfig.for_task(3, 2)
    task = TaskSpec("cooperative", jnp.asarray(1), jnp.asarray(-1))
    assert float(FollowRobot()(w, jnp.asarray(0), task, c)) == pytest.approx(0.6)
    assert float(FollowRobot()(w, jnp.asarray(1), task, c)) == pytest.approx(0.1)
    # Eq. 5: w_{i*, r} + w_{r, g*}, g* = goal 1 = column 4.
    assert float(LeadToGoal()(w, jnp.asarray(0), task, c)) == pytest.approx(0.6 + 0.5)
    assert float(MakeFollow(1, 0)(w, None, task, c)) == pytest.approx(0.3)
    assert float(RemoveEdge(1, 3)(w, None, task, c)) == pytest.approx(-0.5)
    wb = jnp.stack([w, w[::-1]])
    np.testing.assert_allclose(np.asarray(score(wb, jnp.array([0, 1]), 3)), [0.2, 0.5])


def test_constant_velocity_prediction():
    c = GameConfig.for_task(3, 1)
    pos = jnp.array([[[100.0, 100.0], [200.0, 200.0], [300.0, 300.0]]])
    vel = jnp.array([[[1.0, 0.0], [0.0, -1.0], [9.0, 9.0]]])
    p = np.asarray(predict_positions(pos, vel, c, 4))  # (k, actions, G, A, 2)
    assert p.shape == (4, N_ACTIONS, 1, 3, 2)
    np.testing.assert_allclose(p[3, :, 0, 0], [[104, 100]] * N_ACTIONS)
    np.testing.assert_allclose(p[1, 2, 0, 1], [200, 198])
    # The robot repeats each action at 5 units a step, whatever its velocity was.
    np.testing.assert_allclose(
        p[3, :, 0, 2], [[300, 300], [300, 320], [300, 280], [280, 300], [320, 300]]
    )


def test_planner_picks_the_action_a_brute_force_loop_picks():
    params = tiny_params()
    cell = CellSpec("adversarial", 3, 2, 4, seed=3)
    c = cell.config()
    state, task, _ = initial_conditions(cell)
    pol = LFGPolicy(
        params=params,
        objective=FollowRobot(),
        target="closest",
        horizon=4,
        replan_every=1,
        flat=0.0,
    )
    rs = pol.init(jax.random.key(0), state, c, task)
    humans = TaskHumans()
    hs = humans.init(jax.random.key(1), state, c)
    # Jitted, as the games play them (op by op, these steps took most of the test's time).
    human_act = eqx.filter_jit(lambda k, h, s: humans.act(k, h, s, c))
    robot_act = eqx.filter_jit(lambda r, s: pol.act(None, r, s, c))
    stream_step = jax.jit(streaming.step)
    for t in range(6):  # move the game on so that velocities and LSTM states are non-trivial
        a, hs = human_act(jax.random.key(t), hs, state)
        ra, rs = robot_act(rs, state)
        state = step(state, jnp.concatenate([a, ra[None]]), c)
    before = rs
    action, after = robot_act(rs, state)
    # Brute force: for each action, step the stream by hand and read w_{i, r}.
    pos = jnp.moveaxis(state.agent_pos, -1, 0)
    vel = 0.8 * before.vel + 0.2 * jnp.moveaxis(state.agent_vel, -1, 0)
    alive = jnp.moveaxis(state.goal_alive, -1, 0)
    present = jnp.ones(pos.shape[:2], bool)
    s0, _ = stream_step(params, before.stream, pos, present, alive)
    d = np.linalg.norm(np.asarray(pos[:, :2] - pos[:, 2:3]), axis=-1)
    target = d.argmin(axis=1)
    future = predict_positions(pos, vel, c, 4)
    values = np.zeros((N_ACTIONS, 4))
    for a in range(N_ACTIONS):
        s = s0
        for h in range(4):
            s, w = stream_step(params, s, future[h, a], present, alive)
        values[a] = np.asarray(w)[np.arange(4), target, 2]
    np.testing.assert_array_equal(np.asarray(action), values.argmax(axis=0))
    assert np.ptp(values, axis=0).max() > 0  # the choice was not a tie


def test_planner_runs_jitted_in_a_game_and_errors_are_clear():
    params = tiny_params(downsample=5)
    with pytest.raises(LfgError, match="allowed"):
        LFGPolicy(params=params, objective=FollowRobot(), target="nearest")
    with pytest.raises(LfgError, match="k"):
        LFGPolicy(params=params, objective=FollowRobot(), horizon=0)
    with pytest.raises(LfgError, match="unknown policy"):
        make_policy("to_the_moon", "adversarial")
    with pytest.raises(LfgError, match="needs a leadership model"):
        make_policy("LFG_closest_pursuer", "adversarial")
    from lfg.game.rollout import play

    c = GameConfig.for_task(3, 2, max_steps=30)
    cell = CellSpec("cooperative", 3, 2, 3, seed=0)
    state, task, key = initial_conditions(cell)
    pol = make_policy("LFG_influential_pursuer", "cooperative", params, horizon=5)
    tr = play(key, state, c, TaskHumans(), pol, task=task)
    acts = np.asarray(tr.action)[:, 2]
    assert ((acts >= -1) & (acts < 5)).all() and int(tr.final.t.max()) <= 30
    with pytest.raises(LfgError, match="robot"):
        pol.init(None, state, GameConfig(n_humans=2, n_goals=2), task)


def test_bad_objectives_and_targets_are_clear_errors():
    import jax.numpy as jnp

    from lfg.planning.objectives import MakeFollow, RemoveEdge, make_objective
    from lfg.planning.task import TaskSpec

    with pytest.raises(LfgError, match="allowed"):
        make_objective("win_everything")
    with pytest.raises(LfgError, match="bad settings"):
        make_objective("make_follow", follower=1)
    assert make_objective("remove_edge", follower=0, leader=1) == RemoveEdge(0, 1)
    c = GameConfig.for_task(3, 2)
    w = jnp.full((4, 3, 5), 0.25)
    with pytest.raises(LfgError, match="does not exist; allowed 0..2"):
        MakeFollow(follower=0, leader=7)(w, None, None, c)
    assert float(MakeFollow(follower=0, leader=1)(w, None, None, c)[0]) == 0.25
    params = tiny_params(downsample=5)
    state, _, _ = initial_conditions(CellSpec("adversarial", 3, 2, 2, seed=0))
    bad = TaskSpec("edge", jnp.full((2,), -1, jnp.int32), jnp.array([0, 5], jnp.int32))
    with pytest.raises(LfgError, match="target_human"):
        make_policy("LFG_edge", "edge", params).init(None, state, c, bad)


@pytest.mark.parametrize("kind", ["adversarial", "cooperative"])
def test_scoring_only_the_rows_the_objective_reads_is_exact(kind):
    """`score_rows` (the default) gives the values of advancing every pair every step, at
    every phase of the model's down-sampling (k = 7 is not a multiple of 3)."""
    params = tiny_params(downsample=3)
    config = GameConfig.for_task(5, 3)
    cell = CellSpec(kind, 5, 3, 4, seed=5)
    state, task, _ = initial_conditions(cell)
    fast = LFGPolicy(
        params=params, objective=LeadToGoal() if kind == "cooperative" else FollowRobot(), horizon=7
    )
    full = LFGPolicy(params=params, objective=fast.objective, horizon=7, score_rows=False)
    rs = fast.init(None, state, config, task)
    pos = jnp.moveaxis(state.agent_pos, -1, 0)
    alive = jnp.moveaxis(state.goal_alive, -1, 0)
    values = eqx.filter_jit(lambda pol, rs, pos, t: pol.action_values(rs, pos, alive, t, config))
    rng = np.random.default_rng(0)
    for _ in range(7):
        pos = pos + jnp.asarray(rng.normal(0, 2, pos.shape), jnp.float32)
        vel = jnp.asarray(rng.normal(0, 1, pos.shape), jnp.float32)
        rs = PlannerState(rs.graph.update(pos, goal_alive=alive), vel, rs.action, rs.target, task)
        target = jnp.asarray(rng.integers(0, config.n_humans, pos.shape[0]), jnp.int32)
        a, b = values(fast, rs, pos, target), values(full, rs, pos, target)
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-6)
        assert float(jnp.abs(a - a[0]).max()) > 0  # the actions do differ
