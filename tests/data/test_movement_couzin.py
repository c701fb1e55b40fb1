"""Couzin et al. 2005 movement model: data shape, determinism, labels, behaviour, errors."""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lfg.data.movement import couzin
from lfg.data.movement.base import IntRange, MovementModel, Uniform
from lfg.data.movement.couzin import CouzinModel, StepParams
from lfg.errors import LfgError

A, S, G = 8, 120, 6  # one compiled shape for most tests
SMALL = CouzinModel(n_agents=A, n_steps=S, present=IntRange(4, A))
# One faction, no switch, fixed informed share: the preferred direction is the game's base one.
STEER = dict(n_factions=IntRange(1, 1), switch_at=Uniform(2.0, 2.0), present=IntRange(A, A))
STEER |= dict(informed_fraction=Uniform(0.3, 0.3), noise=Uniform(0.02, 0.02))


@pytest.fixture(scope="module")
def ds():
    return SMALL.simulate(jax.random.key(0), G)


def test_shapes_and_absent_slots(ds) -> None:
    assert isinstance(SMALL, MovementModel)
    ds.validate()
    t = int(ds.length.max())
    assert ds.agent_pos.shape == (G, t, A, 2) and ds.agent_pos.dtype == np.float32
    assert ds.agent_present.dtype == bool and ds.leader.dtype == np.int16
    assert ds.n_goals == 0 and ds.meta["units"] == "body lengths"
    for g, gp in enumerate(ds.meta["game_params"]):
        assert ds.length[g] == (S - 1) // gp["stride"] + 1
        n = gp["n_present"]
        assert 4 <= n <= A and 1 <= gp["n_informed"] <= n
        assert ds.agent_present[g, :, :n].all() and not ds.agent_present[g, :, n:].any()
        assert (ds.leader[g, :, n:] == -1).all()
        assert np.isfinite(ds.agent_pos[g]).all()


def test_deterministic_and_fold_in(ds) -> None:
    again = SMALL.simulate(jax.random.key(0), G)
    np.testing.assert_array_equal(again.agent_pos, ds.agent_pos)
    np.testing.assert_array_equal(again.leader, ds.leader)
    assert not np.allclose(ds.agent_pos[0], ds.agent_pos[1])
    few = SMALL.simulate(jax.random.key(0), 2)  # game g depends only on (key, g)
    for g in range(2):
        n = ds.length[g]
        assert few.meta["game_params"][g] == ds.meta["game_params"][g]
        np.testing.assert_allclose(few.agent_pos[g, :n], ds.agent_pos[g, :n], atol=1e-5)
        np.testing.assert_array_equal(few.leader[g, :n], ds.leader[g, :n])
    other = SMALL.simulate(jax.random.key(1), G)
    assert not np.allclose(other.agent_pos[0], ds.agent_pos[0])


def test_label_chains_end_at_informed(ds) -> None:
    for g, gp in enumerate(ds.meta["game_params"]):
        lab = ds.leader[g, : ds.length[g]].astype(int)  # (T, A)
        pres = ds.agent_present[g, : ds.length[g]]
        own = lab == np.arange(A)
        # Informed agents are present all game and label themselves at every step.
        assert (own.sum(1) == gp["n_informed"]).all()
        assert (own == own[0]).all()
        for t in range(lab.shape[0]):
            for i in np.flatnonzero(pres[t]):
                j, seen = i, set()
                while lab[t, j] not in (-1, j):
                    assert j not in seen, "leader cycle"
                    seen.add(j)
                    j = lab[t, j]
                    assert pres[t, j]


def test_leaders_on_a_small_graph() -> None:
    # 0 informed; 1 and 2 perceive 0; 3 perceives 1 and 2 (2 is nearer); 4 perceives 3;
    # 5 perceives no one connected. sees[i, j]: i perceives j.
    sees = np.zeros((6, 6), bool)
    for i, j in [(1, 0), (2, 0), (3, 1), (3, 2), (4, 3), (0, 4), (5, 5)]:
        sees[i, j] = i != j
    dist = np.ones((6, 6), np.float32)
    dist[3, 2] = 0.5
    informed = np.array([True] + [False] * 5)
    lab = couzin.leaders(jnp.asarray(sees), jnp.asarray(dist), jnp.asarray(informed))
    np.testing.assert_array_equal(np.asarray(lab), [0, 0, 0, 2, 3, -1])


def _numpy_step(pos, head, present, informed, pref, noise, p: StepParams):
    """Plain NumPy (float64, loop per agent) reference of one Couzin update."""
    pos, head, pref = (np.asarray(x, np.float64) for x in (pos, head, pref))
    new_pos, new_head = pos.copy(), head.copy()
    for i in np.flatnonzero(present):
        d_r, d_o, d_a = np.zeros(2), np.zeros(2), np.zeros(2)
        n_r = n_o = n_a = 0
        for j in np.flatnonzero(present):
            r = pos[j] - pos[i]
            dist = np.hypot(*r)
            if j == i or np.dot(head[i], r / dist) < -math.cos(p.blind_angle / 2):
                continue
            if dist < p.alpha:
                d_r, n_r = d_r - r / dist, n_r + 1
            elif dist < p.alpha + p.orientation_width:
                d_o, n_o = d_o + head[j], n_o + 1
            elif dist < p.alpha + p.orientation_width + p.attraction_width:
                d_a, n_a = d_a + r / dist, n_a + 1
        if n_r:
            d = d_r
        elif n_o and n_a:
            d = 0.5 * (d_o / np.hypot(*d_o) + d_a / np.hypot(*d_a))
        else:
            d = d_o if n_o else d_a if n_a else head[i]
        d = d / np.hypot(*d)
        if informed[i]:
            d = d + p.omega * pref[i]
            d = d / np.hypot(*d)
        phi = math.atan2(head[i, 1], head[i, 0])
        delta = math.atan2(d[1], d[0]) + noise[i] - phi
        delta = (delta + math.pi) % (2 * math.pi) - math.pi
        phi += max(-p.turn_rate, min(p.turn_rate, delta))
        new_head[i] = [math.cos(phi), math.sin(phi)]
        new_pos[i] = pos[i] + p.speed * new_head[i]
    return new_pos, new_head


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_step_matches_numpy_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a = 7
    pos = rng.uniform(-2.5, 2.5, (a, 2)).astype(np.float32)
    ang = rng.uniform(0, 2 * np.pi, a)
    head = np.stack([np.cos(ang), np.sin(ang)], -1).astype(np.float32)
    g = rng.uniform(0, 2 * np.pi, a)
    pref = np.stack([np.cos(g), np.sin(g)], -1).astype(np.float32)
    present = np.arange(a) < a - 1
    informed = np.arange(a) < 2
    noise = np.zeros(a, np.float32)
    p = StepParams(1.0, 1.5, 2.0, 0.3, 0.4, 1.0, 0.7)
    want = _numpy_step(pos, head, present, informed, pref, noise, p)
    got = couzin.step(*map(jnp.asarray, (pos, head, present, informed, pref, noise)), p)
    np.testing.assert_allclose(np.asarray(got[0]), want[0], atol=1e-5)
    np.testing.assert_allclose(np.asarray(got[1]), want[1], atol=1e-5)


def _heading_cos(ds) -> np.ndarray:
    """(G,) mean cos over the last half between the group's velocity and its direction g."""
    out = []
    for g, gp in enumerate(ds.meta["game_params"]):
        x = ds.agent_pos[g, : ds.length[g], : gp["n_present"]]
        v = np.diff(x, axis=0).mean(1)
        c = v @ [math.cos(gp["direction"]), math.sin(gp["direction"])]
        c = c / np.linalg.norm(v, axis=1)
        out.append(c[len(c) // 2 :].mean())
    return np.array(out)


def test_informed_individuals_steer_the_group() -> None:
    led = CouzinModel(n_agents=A, n_steps=S, omega=Uniform(0.5, 0.5), **STEER)
    blind = CouzinModel(n_agents=A, n_steps=S, omega=Uniform(0.0, 0.0), **STEER)
    keys = [jax.random.key(k) for k in (3, 4, 5)]  # 18 games, one compiled shape
    cos_led = np.concatenate([_heading_cos(led.simulate(k, G)) for k in keys])
    cos_blind = np.concatenate([_heading_cos(blind.simulate(k, G)) for k in keys])
    assert cos_led.mean() > 0.8, cos_led
    # Without omega, g is just an angle drawn apart from the initial heading.
    assert cos_blind.mean() < 0.5 and cos_led.mean() - cos_blind.mean() > 0.4, cos_blind


def test_repulsion_keeps_agents_apart(ds) -> None:
    for g, gp in enumerate(ds.meta["game_params"]):
        n, t = gp["n_present"], ds.length[g]
        x = ds.agent_pos[g, t // 4 : t, :n]  # after the initial disc has spread
        d = np.linalg.norm(x[:, :, None] - x[:, None], axis=-1)[:, *np.triu_indices(n, 1)]
        assert (d < 0.5 * gp["alpha"]).mean() < 0.02
        assert (d < gp["alpha"]).mean() < 0.15


def test_compiles_once(monkeypatch: pytest.MonkeyPatch) -> None:
    guarded = eqx.debug.assert_max_traces(couzin._games.__wrapped__, max_traces=1)
    monkeypatch.setattr(couzin, "_games", jax.jit(guarded, static_argnames=("a", "s")))
    SMALL.simulate(jax.random.key(5), G)
    SMALL.simulate(jax.random.key(6), G)
    # Other ranges are other values, not another program.
    CouzinModel(n_agents=A, n_steps=S, omega=Uniform(0.0, 0.0), **STEER).simulate(
        jax.random.key(7), G
    )
    assert eqx.debug.get_num_traces(guarded) == 1


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(present=IntRange(5, 40)), "present"),
        (dict(speed=Uniform(-0.1, 0.3)), "speed"),
        (dict(alpha=Uniform(1.2, 0.8)), "alpha"),
        (dict(n_factions=IntRange(1, 3)), "n_factions"),
        (dict(informed_fraction=Uniform(0.1, 1.5)), "informed_fraction"),
        (dict(blind_angle=Uniform(0.0, 4.0)), "blind_angle"),
        (dict(record_every=IntRange(0, 2)), "record_every.low"),
        (dict(omega=0.5), "omega"),
        (dict(n_agents=0), "n_agents"),
        (dict(n_steps=2.5), "n_steps"),
    ],
)
def test_bad_settings(kwargs: dict, field: str) -> None:
    with pytest.raises(LfgError) as e:
        CouzinModel(**kwargs)
    assert e.value.field == field


def test_bad_n_games() -> None:
    with pytest.raises(LfgError, match="n_games"):
        SMALL.simulate(jax.random.key(0), 0)
