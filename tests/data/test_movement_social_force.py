"""The social-force crowd of walking groups led by their front walkers."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lfg.data.movement import social_force as sf
from lfg.data.movement.base import IntRange, MovementModel, Uniform, range_arrays
from lfg.data.movement.social_force import SocialForceModel
from lfg.errors import LfgError

# Small games, every step recorded, in a small square so most groups arrive in 25 s.
SMALL = SocialForceModel(
    n_agents=12,
    n_steps=250,
    present=IntRange(6, 12),
    record_every=IntRange(1, 1),
    scene_size=Uniform(12.0, 14.0),
    enter_time=Uniform(0.0, 4.0),
)


@pytest.fixture(scope="module")
def ds():
    return SMALL.simulate(jax.random.key(7), 5)


def test_shapes_dtypes_and_absent_slots(ds):
    assert isinstance(SMALL, MovementModel)
    ds.validate()
    assert ds.agent_pos.shape == (5, 250, 12, 2) and ds.agent_pos.dtype == np.float32
    assert ds.agent_present.dtype == bool and ds.leader.dtype == np.int16
    assert ds.n_goals == 0 and (ds.length == 250).all()
    assert (ds.leader[~ds.agent_present] == -1).all()
    assert (ds.leader[ds.agent_present] >= 0).all()
    for g, p in enumerate(ds.meta["game_params"]):
        assert 6 <= p["present"] <= 12 and sum(p["group_sizes"]) == p["present"]
        assert not ds.agent_present[g, :, p["present"] :].any()  # slots beyond never enter
    assert ds.meta["movement_model"] == "social_force" and ds.meta["units"] == "metres"


def test_same_key_same_data_and_game_g_independent_of_n_games(ds):
    again = SMALL.simulate(jax.random.key(7), 5)
    np.testing.assert_array_equal(again.agent_pos, ds.agent_pos)
    np.testing.assert_array_equal(again.leader, ds.leader)
    two = SMALL.simulate(jax.random.key(7), 2)
    np.testing.assert_array_equal(two.agent_pos, ds.agent_pos[:2])
    np.testing.assert_array_equal(two.agent_present, ds.agent_present[:2])
    assert two.meta["game_params"] == ds.meta["game_params"][:2]
    other = SMALL.simulate(jax.random.key(8), 2)
    assert not np.array_equal(other.agent_pos, two.agent_pos)


def test_followers_point_at_their_own_groups_front_walker(ds):
    a = ds.n_agents
    for g, p in enumerate(ds.meta["game_params"]):
        fronts = p["front_walkers"]
        groups = np.repeat(np.arange(len(fronts)), p["group_sizes"])  # slots run in groups
        for t in range(ds.n_steps):
            lab = ds.leader[g, t]
            for i in np.flatnonzero(ds.agent_present[g, t]):
                f = int(lab[i])
                assert f in fronts and lab[f] == f and ds.agent_present[g, t, f]
                assert groups[f] == groups[i]
            # Following labels from anyone reaches an initiator in one step: no cycles.
            on = lab >= 0
            assert (lab[lab[on]] == lab[on]).all()
        assert len(set(p["front_walkers"])) == len(fronts) <= a


def _walking_groups(ds, dt):
    """(front, members, positions, group velocity) of every walking group at every step."""
    for g, p in enumerate(ds.meta["game_params"]):
        for t in range(ds.n_steps - 1):
            on = ds.agent_present[g, t] & ds.agent_present[g, t + 1]
            x = ds.agent_pos[g, t]
            v = (ds.agent_pos[g, t + 1] - x) / dt
            for f in p["front_walkers"]:
                mem = np.flatnonzero(on & (ds.leader[g, t] == f))
                mem = mem[mem != f]
                vg = v[np.append(mem, f)].mean(0)
                if on[f] and len(mem) and np.linalg.norm(vg) > 0.3:
                    yield f, mem, x, vg


def test_front_walkers_walk_ahead_and_groups_stay_together(ds):
    ahead, spread = [], []
    for f, mem, x, vg in _walking_groups(ds, SMALL.dt):
        ahead += list((x[f] - x[mem]) @ (vg / np.linalg.norm(vg)) > 0)
        group = x[np.append(mem, f)]
        spread += list(np.linalg.norm(group - group.mean(0), axis=1))
    assert len(ahead) > 500
    assert np.mean(ahead) > 0.7
    assert np.mean(np.asarray(spread) < 3.0) > 0.95


def test_bodies_rarely_overlap_and_people_arrive(ds):
    close = pairs = 0
    for g, p in enumerate(ds.meta["game_params"]):
        for t in range(ds.n_steps):
            x = ds.agent_pos[g, t][ds.agent_present[g, t]]
            d = np.linalg.norm(x[:, None] - x[None], axis=-1)[np.triu_indices(len(x), 1)]
            close += int((d < 2 * p["radius"]).sum())
            pairs += d.size
    assert pairs > 0 and close / pairs < 0.01
    came = ds.agent_present.any(1)
    left = came & ~ds.agent_present[:, -1]
    assert came.sum() == sum(p["present"] for p in ds.meta["game_params"])
    assert left.sum() / came.sum() > 0.8
    # Those who left did so at their destination (their front walker's: within a group).
    for g, p in enumerate(ds.meta["game_params"]):
        for f, dest in zip(p["front_walkers"], p["destination"], strict=True):
            if left[g, f]:
                last = np.flatnonzero(ds.agent_present[g, :, f])[-1]
                assert np.linalg.norm(ds.agent_pos[g, last, f] - dest) < 1.0


def test_simulate_compiles_once_for_new_keys_and_ranges(monkeypatch):
    guarded = eqx.debug.assert_max_traces(sf._simulate, max_traces=1)
    monkeypatch.setattr(sf, "_simulate_jit", jax.jit(guarded, static_argnums=(3, 4)))
    m = SocialForceModel(n_agents=4, n_steps=6, present=IntRange(2, 4))
    m.simulate(jax.random.key(0), 2)
    m.simulate(jax.random.key(1), 2)
    # Ranges are traced: other settings of the same shapes reuse the program.
    SocialForceModel(
        n_agents=4, n_steps=6, present=IntRange(1, 3), speed=Uniform(1.0, 1.0)
    ).simulate(jax.random.key(2), 2)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"present": IntRange(8, 30)}, "present"),
        ({"speed": Uniform(-1.0, 1.2)}, "speed"),
        ({"tau": Uniform(0.6, 0.4)}, "tau"),
        ({"group_size": IntRange(0, 3)}, "group_size.low"),
        ({"n_agents": 0}, "n_agents"),
        ({"dt": 0.0}, "dt"),
        ({"record_every": IntRange(1, 1000)}, "record_every"),
        ({"anisotropy": Uniform(0.2, 1.5)}, "anisotropy"),
    ],
)
def test_bad_settings_name_the_field(kwargs, field):
    with pytest.raises(LfgError) as e:
        SocialForceModel(**kwargs)
    assert e.value.field == field


def _reference_step(g, pos, vel, dt):
    """One noise-free step of every agent (all present), written out with loops."""
    s = {k: float(v) for k, v in g.s.items()}
    a = len(pos)
    unit = lambda v: v / max(np.linalg.norm(v), 1e-6)
    acc = np.zeros_like(pos)
    for i in range(a):
        lead = g.leader[i]
        if lead == i:
            v_des = g.v0[i] * unit(g.dest[i] - pos[i])
        else:
            h = unit(g.dest[i] - pos[lead])
            place = pos[lead] - g.back[i] * h + g.side[i] * np.array([-h[1], h[0]])
            aim = place + vel[lead] - pos[i]  # one second ahead
            v_des = min(g.vmax[i], np.linalg.norm(aim)) * unit(aim)
        f = (v_des - vel[i]) / s["tau"]
        e = unit(vel[i])
        for j in range(a):
            if j == i:
                continue
            d = np.linalg.norm(pos[i] - pos[j])
            n = (pos[i] - pos[j]) / d
            w = s["anisotropy"] + (1 - s["anisotropy"]) * (1 - e @ n) / 2
            f += s["strength"] * np.exp((2 * s["radius"] - d) / s["range_b"]) * w * n
        mates = [j for j in range(a) if g.group[j] == g.group[i]]
        if len(mates) > 1:
            to_com = pos[mates].mean(0) - pos[i]
            if np.linalg.norm(to_com) > (len(mates) - 1) / 2:
                f += s["group_attraction"] * unit(to_com)
            for j in mates:
                d = np.linalg.norm(pos[i] - pos[j])
                if j != i and d < s["group_spacing"]:
                    f += s["group_repulsion"] * (pos[i] - pos[j]) / d
            turn = np.arccos(np.clip(e @ unit(to_com), -1, 1))
            f -= s["gaze"] * max(turn - np.pi / 2, 0.0) * vel[i]
        acc[i] = f
    v = vel + dt * acc
    speed = np.linalg.norm(v, axis=1)
    v *= np.minimum(1.0, g.vmax / speed)[:, None]
    return pos + dt * v, v


def test_step_matches_a_numpy_reference():
    m = SocialForceModel(n_agents=6, present=IntRange(6, 6), group_size=IntRange(2, 3))
    g = jax.jit(sf._draw, static_argnums=2)(range_arrays(m), jax.random.key(3), 6, m.dt)
    step = jax.jit(sf._step)
    rng = np.random.default_rng(0)
    # A tiny crowd near each other (so every force acts), with everyone present.
    pos = (rng.uniform(0, 3, (6, 2)) + np.asarray(g.start[:1])).astype(np.float32)
    vel = rng.normal(0, 0.8, (6, 2)).astype(np.float32)
    vel[0] = [0.05, 0.0]  # a near-standstill: the heading's unit vector stays finite
    present = jnp.ones(6, bool)
    got = step(g, jnp.asarray(pos), jnp.asarray(vel), present, jnp.zeros((6, 2)), m.dt)
    gn = jax.tree.map(
        lambda x: np.asarray(x).astype(np.float64 if x.dtype == jnp.float32 else x.dtype), g
    )
    want = _reference_step(gn, pos.astype(np.float64), vel.astype(np.float64), m.dt)
    for x, y in zip(got, want, strict=True):
        np.testing.assert_allclose(np.asarray(x), y, rtol=1e-5, atol=1e-5)
    # Absent slots neither move nor push: where they stand does not matter.
    alone = present.at[1:].set(False)
    moved = pos.copy()
    moved[1:] += 0.3
    p1, _ = step(g, jnp.asarray(pos), jnp.asarray(vel), alone, jnp.zeros((6, 2)), m.dt)
    p2, _ = step(g, jnp.asarray(moved), jnp.asarray(vel), alone, jnp.zeros((6, 2)), m.dt)
    np.testing.assert_array_equal(np.asarray(p1[1:]), pos[1:])
    np.testing.assert_array_equal(np.asarray(p1[0]), np.asarray(p2[0]))
