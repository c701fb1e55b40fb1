"""The body rule: agents are discs; no move pushes into another agent (lfg.game.bodies)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from reference import bodies_reference

from lfg.errors import LfgError
from lfg.game.bodies import blocked_moves, contact_distance, resolve_moves
from lfg.game.config import GameConfig
from lfg.game.core import DOWN, LEFT, RIGHT, STAY, UP, agent_speeds, make_state, reset_batch, step


def crowded(n_games=256, body_radius=3.0):
    """Six agents (five humans and the robot) packed into a small plane: contacts are common."""
    c = GameConfig(
        n_humans=5,
        n_goals=1,
        has_robot=True,
        canvas=40.0,
        margin=2.0,
        min_separation=4.0,
        body_radius=body_radius,
        capture_radius=0.01,  # nobody captures: the games never end
        max_steps=10_000,
    )
    return c, reset_batch(jax.random.key(0), c, n_games)


def pair_distances(pos):
    """(A, A, B) distances of a batch-last (A, 2, B) position array."""
    d = pos[:, None] - pos[None]
    return np.hypot(d[:, :, 0], d[:, :, 1])


def test_no_pair_ends_closer_than_contact_unless_it_was_already():
    c, s = crowded()
    rng = np.random.default_rng(0)
    contact = contact_distance(c)
    n_contacts = 0
    for _ in range(60):
        before = pair_distances(np.asarray(s.agent_pos))
        acts = jnp.asarray(rng.integers(0, 5, size=(6, 256)), jnp.int32)
        s = step(s, acts, c)
        after = pair_distances(np.asarray(s.agent_pos))
        off = ~np.eye(6, dtype=bool)[:, :, None]
        ok = after >= np.minimum(contact, before) - 1e-3
        assert ok[np.broadcast_to(off, ok.shape)].all()
        n_contacts += int(((after < contact + 1.0) & off).sum())
    assert n_contacts > 100  # the test does exercise the rule


def test_step_matches_the_numpy_reference_in_a_crowd():
    c, s = crowded(n_games=32)
    rng = np.random.default_rng(1)
    speeds = agent_speeds(c)
    for _ in range(30):
        acts = rng.integers(0, 5, size=(6, 32))
        old = np.asarray(s.agent_pos, np.float64)
        s = step(s, jnp.asarray(acts, jnp.int32), c)
        for b in range(32):
            new = old[:, :, b].copy()
            new[:, 0] = np.clip(new[:, 0] + np.array([0, 0, 0, -1, 1])[acts[:, b]] * speeds, 0, 40)
            new[:, 1] = np.clip(new[:, 1] + np.array([0, 1, -1, 0, 0])[acts[:, b]] * speeds, 0, 40)
            want = bodies_reference(old[:, :, b], new, speeds, c.body_radius)
            np.testing.assert_allclose(np.asarray(s.agent_pos[..., b]), want, atol=1e-3)


def test_a_move_into_a_body_is_cancelled_and_a_move_out_is_not():
    c = GameConfig(n_humans=2, n_goals=1, body_radius=3.0)
    s = make_state([[100, 100], [106.5, 100]], [[400, 400]], c)
    s2 = step(s, jnp.array([RIGHT, STAY]), c)  # would end 5.5 apart: cancelled
    np.testing.assert_allclose(np.asarray(s2.agent_pos[0]), [100, 100])
    np.testing.assert_allclose(np.asarray(s2.agent_vel[0]), [0, 0])
    s3 = step(s, jnp.array([UP, STAY]), c)  # ends 6.58 apart: allowed
    np.testing.assert_allclose(np.asarray(s3.agent_pos[0]), [100, 101])
    # Already overlapping (placed so by hand): moving apart is allowed, closer is not.
    s = make_state([[100, 100], [102, 100]], [[400, 400]], c)
    np.testing.assert_allclose(
        np.asarray(step(s, jnp.array([LEFT, STAY]), c).agent_pos[0]), [99, 100]
    )
    np.testing.assert_allclose(
        np.asarray(step(s, jnp.array([RIGHT, STAY]), c).agent_pos[0]), [100, 100]
    )


def test_of_two_movers_that_would_collide_the_faster_one_yields():
    c = GameConfig(n_humans=1, n_goals=1, has_robot=True, body_radius=3.0)
    # Each move alone is fine against the other's current position; together they overlap.
    s = make_state([[100, 100], [106, 94.5]], [[400, 400]], c)
    s2 = step(s, jnp.array([RIGHT, UP]), c)
    np.testing.assert_allclose(np.asarray(s2.agent_pos), [[101, 100], [106, 94.5]])
    # Two humans: the higher index yields.
    c = GameConfig(n_humans=2, n_goals=1, body_radius=3.0)
    s = make_state([[100, 100], [107.5, 100]], [[400, 400]], c)
    s2 = step(s, jnp.array([RIGHT, LEFT]), c)
    np.testing.assert_allclose(np.asarray(s2.agent_pos), [[101, 100], [107.5, 100]])


def test_blocked_moves_are_the_moves_step_cancels():
    c, s = crowded(n_games=64)
    speeds = agent_speeds(c)
    blocked = np.asarray(blocked_moves(s.agent_pos, speeds, c))  # (6, 5, 64)
    assert not blocked[:, STAY].any() and blocked.any()
    for agent in range(6):
        for a in (UP, DOWN, LEFT, RIGHT):
            acts = jnp.zeros((6, 64), jnp.int32).at[agent].set(a)
            moved = np.asarray(step(s, acts, c).agent_pos[agent] != s.agent_pos[agent]).any(axis=0)
            would_move = np.asarray(
                jnp.clip(
                    s.agent_pos[agent]
                    + speeds[agent]
                    * jnp.array([[0, 0, 0, -1, 1][a], [0, 1, -1, 0, 0][a]])[:, None],
                    0,
                    c.canvas,
                )
                != s.agent_pos[agent]
            ).any(axis=0)
            np.testing.assert_array_equal(moved, would_move & ~blocked[agent, a])


def test_zero_radius_turns_bodies_off():
    c = GameConfig(n_humans=2, n_goals=1, body_radius=0.0)
    s = make_state([[100, 100], [101, 100]], [[400, 400]], c)
    s2 = step(s, jnp.array([RIGHT, STAY]), c)
    np.testing.assert_allclose(np.asarray(s2.agent_pos[0]), [101, 100])
    assert not np.asarray(blocked_moves(s.agent_pos, agent_speeds(c), c)).any()
    old = jnp.zeros((2, 2))
    np.testing.assert_array_equal(np.asarray(resolve_moves(old, old + 1, agent_speeds(c), c)), 1)


def test_bodies_do_not_retrace_and_the_same_actions_give_the_same_state():
    c, s = crowded(n_games=8)

    @eqx.debug.assert_max_traces(max_traces=1)
    def f(s, a):
        return step(s, a, c)

    jf = jax.jit(f)
    a = jnp.full((6, 8), RIGHT, jnp.int32)
    s1, s2 = jf(s, a), jf(s, a)
    np.testing.assert_array_equal(np.asarray(s1.agent_pos), np.asarray(s2.agent_pos))
    jf(s1, a)


@pytest.mark.parametrize("radius", [-1.0, 50.0, "3"])
def test_bad_body_radius_names_the_field(radius):
    with pytest.raises(LfgError, match="body_radius"):
        GameConfig(body_radius=radius)
