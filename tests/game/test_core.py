import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from reference import step_reference

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.core import (
    DOWN,
    LEFT,
    RIGHT,
    STAY,
    UP,
    agent_speeds,
    make_state,
    reset,
    reset_batch,
    step,
)
from lfg.game.state import batch_first, batch_last, index_game


def cfg(**kw):
    base = dict(n_humans=2, n_goals=1)
    base.update(kw)
    return GameConfig(**base)


@pytest.mark.parametrize(
    ("action", "delta"),
    [(STAY, (0, 0)), (UP, (0, 1)), (DOWN, (0, -1)), (LEFT, (-1, 0)), (RIGHT, (1, 0))],
)
def test_each_action_moves_humans_one_unit_and_robot_five(action, delta):
    c = cfg(has_robot=True)
    s = make_state([[100, 100], [200, 200], [300, 300]], [[450, 450]], c)
    s2 = step(s, jnp.full((3,), action), c)
    moved = np.asarray(s2.agent_pos - s.agent_pos)
    np.testing.assert_allclose(moved[0], delta)
    np.testing.assert_allclose(moved[1], delta)
    np.testing.assert_allclose(moved[2], 5 * np.asarray(delta))
    np.testing.assert_allclose(np.asarray(s2.agent_vel), moved)
    assert int(s2.t) == 1


def test_positions_stay_inside_canvas():
    c = cfg(n_humans=2, has_robot=True)
    s = make_state([[0, 0], [500, 500], [2, 498]], [[250, 250]], c)
    for _ in range(3):
        s = step(s, jnp.array([LEFT, RIGHT, UP]), c)
        s = step(s, jnp.array([DOWN, UP, LEFT]), c)
    p = np.asarray(s.agent_pos)
    assert (p >= 0).all() and (p <= 500).all()
    np.testing.assert_allclose(p[0], [0, 0])
    np.testing.assert_allclose(p[1], [500, 500])
    np.testing.assert_allclose(p[2], [0, 500])


def test_capture_needs_capture_count_agents_at_once():
    c = cfg(n_humans=3, n_goals=2, capture_count=2, capture_radius=5.0, end_on="all")
    s = make_state([[100, 100], [100, 104], [300, 300]], [[100, 102], [400, 400]], c)
    s1 = step(s, jnp.array([STAY, STAY, STAY]), c)
    assert np.asarray(s1.goal_alive).tolist() == [False, True]
    assert int(s1.captured_at[0]) == 1 and int(s1.first_captured) == 0
    assert not bool(s1.done)  # "all": one goal is left
    # One agent alone at the remaining goal is not enough.
    s2 = make_state([[400, 401], [10, 10], [20, 20]], [[100, 102], [400, 400]], c)
    assert bool(step(s2, jnp.zeros(3, jnp.int32), c).goal_alive[1])


def test_end_on_first_ends_at_first_capture_and_all_needs_every_goal():
    first = cfg(n_humans=1, n_goals=2, end_on="first")
    s = make_state([[100, 100]], [[100, 101], [400, 400]], first)
    assert bool(step(s, jnp.zeros(1, jnp.int32), first).done)
    every = cfg(n_humans=1, n_goals=2, end_on="all")
    s = make_state([[100, 100]], [[100, 101], [100, 99]], every)
    s1 = step(s, jnp.zeros(1, jnp.int32), every)
    assert bool(s1.done) and not np.asarray(s1.goal_alive).any()


def test_time_limit_and_done_games_are_frozen():
    c = cfg(max_steps=3)
    s = make_state([[100, 100], [300, 300]], [[450, 450]], c)
    for _ in range(3):
        s = step(s, jnp.array([UP, UP]), c)
    assert bool(s.done) and int(s.t) == 3
    s2 = step(s, jnp.array([RIGHT, RIGHT]), c)
    np.testing.assert_array_equal(np.asarray(s2.agent_pos), np.asarray(s.agent_pos))
    assert int(s2.t) == 3


def test_robot_captures_setting():
    c = cfg(n_humans=1, has_robot=True, capture_count=1, robot_captures=False)
    s = make_state([[10, 10], [100, 100]], [[100, 101]], c)
    assert bool(step(s, jnp.zeros(2, jnp.int32), c).goal_alive[0])
    c2 = cfg(n_humans=1, has_robot=True, capture_count=1, robot_captures=True)
    s = make_state([[10, 10], [100, 100]], [[100, 101]], c2)
    assert not bool(step(s, jnp.zeros(2, jnp.int32), c2).goal_alive[0])


def test_batched_step_matches_numpy_reference():
    c = GameConfig(
        n_humans=3,
        n_goals=2,
        has_robot=True,
        capture_count=2,
        capture_radius=30.0,
        end_on="all",
        max_steps=40,
        min_separation=5.0,
    )
    n = 64
    s = reset_batch(jax.random.key(3), c, n)
    rng = np.random.default_rng(0)
    ref = [
        [
            np.asarray(s.agent_pos[..., b], float),
            np.asarray(s.goal_pos[..., b]),
            np.ones(2, bool),
            0,
            False,
        ]
        for b in range(n)
    ]
    for _ in range(40):
        acts = rng.integers(0, 5, size=(4, n))
        s = step(s, jnp.asarray(acts, jnp.int32), c)
        for b in range(n):
            p, g, al, t, d = ref[b]
            p, al, t, d = step_reference(
                p,
                g,
                al,
                t,
                d,
                acts[:, b],
                agent_speeds(c),
                c.canvas,
                c.capture_radius,
                c.needed,
                c.end_on,
                c.max_steps,
                c.body_radius,
            )
            ref[b] = [p, g, al, t, d]
    for b in range(n):
        np.testing.assert_allclose(np.asarray(s.agent_pos[..., b]), ref[b][0], atol=1e-4)
        assert np.asarray(s.goal_alive[..., b]).tolist() == ref[b][2].tolist()
        assert int(s.t[b]) == ref[b][3] and bool(s.done[b]) == ref[b][4]


def test_vmap_over_games_equals_batch_last_layout():
    c = GameConfig(n_humans=3, n_goals=2)
    keys = jax.random.split(jax.random.key(0), 8)
    s_first = jax.vmap(reset, in_axes=(0, None))(keys, c)
    acts = jax.random.randint(jax.random.key(1), (8, 3), 0, 5)
    a = jax.vmap(step, in_axes=(0, 0, None))(s_first, acts, c)
    b = step(batch_last(s_first), acts.T, c)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(batch_first(b)), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    one = step(index_game(batch_last(s_first), 2), acts[2], c)
    np.testing.assert_array_equal(np.asarray(one.agent_pos), np.asarray(a.agent_pos[2]))


def test_reset_is_deterministic_in_bounds_and_separated():
    c = GameConfig(n_humans=4, n_goals=3, min_separation=40.0)
    a = reset(jax.random.key(7), c)
    b = reset(jax.random.key(7), c)
    np.testing.assert_array_equal(np.asarray(a.agent_pos), np.asarray(b.agent_pos))
    pos = np.concatenate([np.asarray(a.agent_pos), np.asarray(a.goal_pos)])
    assert (pos >= c.margin).all() and (pos <= c.canvas - c.margin).all()
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1) + np.eye(len(pos)) * 1e9
    assert d.min() >= c.min_separation
    other = reset(jax.random.key(8), c)
    assert not np.array_equal(np.asarray(other.agent_pos), np.asarray(a.agent_pos))


def test_step_does_not_retrace_for_same_shapes():
    c = GameConfig(n_humans=2, n_goals=2)

    @eqx.debug.assert_max_traces(max_traces=1)
    def f(s, a):
        return step(s, a, c)

    jf = jax.jit(f)
    s = reset_batch(jax.random.key(0), c, 4)
    for k in range(3):
        s = jf(s, jnp.full((2, 4), k % 5, jnp.int32))
    assert int(s.t[0]) == 3


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        (dict(n_humans=0), "n_humans"),
        (dict(n_goals=0), "n_goals"),
        (dict(canvas=0.0), "canvas"),
        (dict(canvas=-5.0), "canvas"),
        (dict(capture_count=5), "capture_count"),
        (dict(end_on="never"), "end_on"),
        (dict(max_steps=0), "max_steps"),
    ],
)
def test_bad_config_names_the_field(kw, field):
    with pytest.raises(LfgError, match=field) as e:
        cfg(**kw)
    assert e.value.field == field


def test_positions_outside_canvas_are_rejected():
    c = cfg()
    with pytest.raises(LfgError, match="agent_pos.*inside the canvas"):
        make_state([[-1, 0], [10, 10]], [[20, 20]], c)
    with pytest.raises(LfgError, match="goal_pos"):
        make_state([[1, 0], [10, 10]], [[20, 501]], c)
    with pytest.raises(LfgError, match="expected shape"):
        make_state([[1, 0]], [[20, 20]], c)


def test_for_task_is_the_papers_setup():
    c = GameConfig.for_task(5, 3)
    assert (c.n_humans, c.n_agents, c.has_robot, c.needed) == (4, 5, True, 3)
    assert (c.human_speed, c.robot_speed, c.max_steps, c.canvas) == (1.0, 5.0, 1000, 500.0)
    with pytest.raises(LfgError, match="players"):
        GameConfig.for_task(1, 2)
