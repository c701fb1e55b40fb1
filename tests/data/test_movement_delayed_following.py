"""Time-delayed following (Nagy et al. 2010): labels, the measured delay, one compile."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lfg.data.movement import delayed_following as df
from lfg.data.movement.base import IntRange, Uniform, range_arrays
from lfg.errors import LfgError

# A still hierarchy: every follower keeps its leader, one faction, exact delays.
STILL = dict(
    switch_rate=Uniform(0.0, 0.0),
    split_rate=Uniform(0.0, 0.0),
    merge_rate=Uniform(0.0, 0.0),
    factions=IntRange(1, 1),
    record_every=IntRange(1, 1),
)
SMALL = dict(n_agents=6, n_steps=120)


def _chains_end_at_initiators(label: np.ndarray) -> bool:
    """label (A,): own index initiator, -1 absent; every chain reaches an initiator."""
    a = label.shape[0]
    for i in range(a):
        j, seen = i, 0
        while label[j] >= 0 and label[j] != j:
            j = int(label[j])
            seen += 1
            if seen > a:
                return False
    return True


@pytest.fixture(scope="module")
def changing() -> tuple[df.DelayedFollowingModel, object]:
    m = df.DelayedFollowingModel(
        **SMALL,
        present=IntRange(3, 6),
        switch_rate=Uniform(0.02, 0.05),
        split_rate=Uniform(0.01, 0.02),
        merge_rate=Uniform(0.02, 0.05),
    )
    return m, m.simulate(jax.random.key(0), 3)


def test_games_are_goal_less_flocks_with_known_leaders(changing):
    m, ds = changing
    ds.validate()
    assert ds.n_goals == 0 and ds.agent_pos.shape[2:] == (6, 2) and ds.n_games == 3
    assert ds.meta["movement_model"] == "delayed_following" and len(ds.meta["game_params"]) == 3
    for g in range(ds.n_games):
        n = ds.meta["game_params"][g]["present"]
        assert 3 <= n <= 6
        present = ds.agent_present[g, : ds.length[g]]
        assert present[:, :n].all() and not present[:, n:].any()
        lab = ds.leader[g, : ds.length[g]]
        assert (lab[:, n:] == -1).all() and (lab[:, :n] >= 0).all() and (lab < n).all()
        # Every step has an initiator, and every chain climbs to one.
        assert ((lab == np.arange(6)).any(axis=1)).all()
        assert all(_chains_end_at_initiators(row) for row in lab)


def test_the_hierarchy_changes_only_when_its_rates_say_so(changing):
    _, ds = changing
    assert any((np.diff(ds.leader[g], axis=0) != 0).any() for g in range(ds.n_games))
    still = df.DelayedFollowingModel(**SMALL, **STILL).simulate(jax.random.key(1), 3)
    assert all((still.leader[g] == still.leader[g, :1]).all() for g in range(3))


def test_game_g_depends_only_on_the_key_and_g():
    m = df.DelayedFollowingModel(**SMALL)
    a = m.simulate(jax.random.key(7), 3)
    b = m.simulate(jax.random.key(7), 4)
    c = m.simulate(jax.random.key(8), 3)
    for g in range(3):
        t = a.length[g]
        assert b.length[g] == t
        np.testing.assert_array_equal(a.agent_pos[g, :t], b.agent_pos[g, :t])
        np.testing.assert_array_equal(a.leader[g, :t], b.leader[g, :t])
    assert not np.array_equal(a.agent_pos, c.agent_pos[:, : a.n_steps])


@pytest.mark.parametrize("delay", [1, 4])
def test_directional_correlation_peaks_at_the_followers_delay(delay):
    # Nagy's measure: C_ij(tau) = <v_i(t + tau) . v_j(t)> over t, unit velocities.
    m = df.DelayedFollowingModel(
        **SMALL,
        present=IntRange(6, 6),
        delay=IntRange(delay, delay),
        noise=Uniform(0.02, 0.02),
        wander=Uniform(0.15, 0.15),
        attraction=Uniform(0.3, 0.3),
        max_turn=Uniform(0.5, 0.5),
        **STILL,
    )
    ds = m.simulate(jax.random.key(3), 3)
    peaks = []
    for g in range(ds.n_games):
        v = np.diff(ds.agent_pos[g], axis=0)
        v /= np.linalg.norm(v, axis=-1, keepdims=True)
        for i, j in enumerate(ds.leader[g, 0]):
            if j != i:
                c = [np.mean(np.sum(v[k:, i] * v[: len(v) - k, j], -1)) for k in range(10)]
                peaks.append(int(np.argmax(c)))
    # The pull to the place behind the leader adds a little lag of its own.
    assert np.median(peaks) == delay and all(delay <= k <= delay + 1 for k in peaks), peaks


def test_followers_keep_up_with_their_leaders():
    ds = df.DelayedFollowingModel(**SMALL, **STILL).simulate(jax.random.key(4), 3)
    for g in range(ds.n_games):
        n = ds.meta["game_params"][g]["present"]
        spacing = ds.meta["game_params"][g]["spacing"]
        lab = ds.leader[g, -1, :n]
        pos = ds.agent_pos[g, -1, :n]
        gap = np.linalg.norm(pos - pos[lab], axis=-1)
        assert np.median(gap[lab != np.arange(n)]) < 4 * spacing


def _step_numpy(p: df._Params, s: df._State) -> tuple[np.ndarray, np.ndarray]:
    """Reference of one noise-free step: (A, 2) new positions, (A,) new headings."""
    pos, heading, hist = (np.asarray(x, np.float64) for x in (s.pos, s.heading, s.history))
    lead, t = np.asarray(s.leader), int(s.t)
    a = pos.shape[0]
    spacing, attraction = float(p.spacing), float(p.attraction)
    new_pos, new_head = pos.copy(), heading.copy()
    for i in range(a):
        j = lead[i]
        if j == i:
            new_pos[i] += p.speed[i] * np.array([np.cos(heading[i]), np.sin(heading[i])])
            continue
        delayed = hist[(t - int(p.delay[i]) + 1) % hist.shape[0], j]
        hj = heading[j]
        place = (
            pos[j]
            - spacing * np.array([np.cos(hj), np.sin(hj)])
            + p.offset[i] * spacing * np.array([-np.sin(hj), np.cos(hj)])
        )
        want = (
            np.array([np.cos(delayed), np.sin(delayed)]) + attraction * (place - pos[i]) / spacing
        )
        for k in range(a):
            d = pos[i] - pos[k]
            if k != i and np.linalg.norm(d) < df._MIN_GAP_SHARE * spacing:
                want += 2.0 * d / np.linalg.norm(d)
        turn = (np.arctan2(want[1], want[0]) - heading[i] + np.pi) % (2 * np.pi) - np.pi
        h = heading[i] + np.clip(turn, -p.max_turn, p.max_turn)
        new_head[i] = (h + np.pi) % (2 * np.pi) - np.pi
        behind = np.dot(place - pos[i], [np.cos(heading[i]), np.sin(heading[i])]) / spacing
        speed = p.speed[i] * np.clip(1 + df._CATCH_UP_GAIN * behind, *df._SPEED_FACTORS)
        new_pos[i] += speed * np.array([np.cos(new_head[i]), np.sin(new_head[i])])
    return new_pos, new_head


def test_one_step_matches_the_numpy_reference():
    a = 4
    p = df._Params(
        present=jnp.ones(a, bool),
        priority=jnp.arange(a, dtype=jnp.float32),
        speed=jnp.array([1.0, 0.9, 1.1, 1.2]),
        delay=jnp.array([1, 2, 3, 1], jnp.int32),
        offset=jnp.array([0.0, 0.5, -0.5, 0.2]),
        spacing=jnp.float32(2.0),
        attraction=jnp.float32(0.4),
        max_turn=jnp.float32(0.3),
        noise=jnp.float32(0.0),
        wander=jnp.float32(0.0),
        switch_rate=jnp.float32(0.0),
        split_rate=jnp.float32(0.0),
        merge_rate=jnp.float32(0.0),
        factions=jnp.int32(1),
    )
    rng = np.random.default_rng(0)
    s = df._State(
        pos=jnp.asarray(rng.normal(0, 2, (a, 2)), jnp.float32).at[3].set(jnp.array([0.1, 0.1])),
        heading=jnp.asarray(rng.uniform(-3, 3, a), jnp.float32),
        history=jnp.asarray(rng.uniform(-3, 3, (3, a)), jnp.float32),
        leader=jnp.array([0, 0, 1, 1], jnp.int32),
        t=jnp.int32(5),
    )
    new, (pos_then, labels) = jax.jit(df._step)(p, s, jax.random.key(0))
    want_pos, want_head = _step_numpy(p, s)
    np.testing.assert_allclose(np.asarray(new.pos), want_pos, atol=1e-5)
    np.testing.assert_allclose(np.asarray(new.heading), want_head, atol=1e-5)
    assert labels.tolist() == [0, 0, 1, 1] and np.array_equal(pos_then, s.pos)


def test_one_compiled_program_serves_every_setting_of_a_structure():
    m = df.DelayedFollowingModel(**SMALL)
    keys = jax.random.split(jax.random.key(0), 3)
    df._simulate(range_arrays(m), keys, 6, 120, df.MAX_DELAY)
    before = df._simulate._cache_size()
    other = df.DelayedFollowingModel(**SMALL, speed=Uniform(2.0, 3.0), noise=Uniform(0.3, 0.4))
    df._simulate(range_arrays(other), jax.random.split(jax.random.key(1), 3), 6, 120, df.MAX_DELAY)
    assert df._simulate._cache_size() == before


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        (dict(present=IntRange(2, 13)), "present"),
        (dict(speed=Uniform(0.0, 1.0)), "speed"),
        (dict(noise=Uniform(0.3, 0.1)), "noise"),
        (dict(delay=IntRange(0, 3)), "delay"),
        (dict(n_agents=0), "n_agents"),
    ],
)
def test_bad_settings_name_the_field(kw, field):
    with pytest.raises(LfgError) as e:
        df.DelayedFollowingModel(**kw)
    assert e.value.field.startswith(field)


def test_bad_game_count_names_the_field():
    with pytest.raises(LfgError, match="n_games"):
        df.DelayedFollowingModel(**SMALL).simulate(jax.random.key(0), 0)
