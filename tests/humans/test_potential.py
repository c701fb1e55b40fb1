import jax
import jax.numpy as jnp
import numpy as np
import pytest
from reference import best_action_reference, force_reference

from lfg.errors import LfgError
from lfg.humans.noise import NoiseConfig, choose_action
from lfg.humans.potential import FieldConfig, force, greedy_action, potential

jax.config.update("jax_enable_x64", False)


def scene(rng, n=3, k=2, j=4):
    q = rng.uniform(50, 450, size=(n, 2))
    att = rng.uniform(50, 450, size=(n, k, 2))
    att_w = rng.uniform(0.1, 1.0, size=(n, k))
    # Obstacles near the agents so that the repulsion is active.
    rep = q[rng.integers(0, n, j)] + rng.uniform(-25, 25, size=(j, 2))
    rep_w = rng.uniform(0.0, 1.0, size=(n, j))
    return q, att, att_w, rep, rep_w


@pytest.mark.parametrize("repulsion", ["squared", "linear"])
@pytest.mark.parametrize("quad_radius", [None, 20.0])
def test_force_is_minus_gradient_of_potential(repulsion, quad_radius):
    field = FieldConfig(repulsion=repulsion, quad_radius=quad_radius)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, att, att_w, rep, rep_w = (jnp.asarray(x, jnp.float32) for x in scene(rng))
        f = force(q, att, att_w, rep, rep_w, field)
        g = jax.grad(lambda q, *a: potential(q, *a, field).sum())(q, att, att_w, rep, rep_w)
        np.testing.assert_allclose(np.asarray(f), -np.asarray(g), rtol=2e-3, atol=2e-3)


def test_force_matches_central_finite_differences():
    field = FieldConfig()
    rng = np.random.default_rng(1)
    q, att, att_w, rep, rep_w = scene(rng)

    def u(qq):
        return np.asarray(
            potential(
                jnp.asarray(qq),
                jnp.asarray(att),
                jnp.asarray(att_w),
                jnp.asarray(rep),
                jnp.asarray(rep_w),
                field,
            ),
            np.float64,
        )

    h = 1e-2
    f = np.asarray(
        force(
            jnp.asarray(q),
            jnp.asarray(att),
            jnp.asarray(att_w),
            jnp.asarray(rep),
            jnp.asarray(rep_w),
            field,
        )
    )
    for axis in range(2):
        dq = np.zeros_like(q)
        dq[:, axis] = h
        fd = -(u(q + dq) - u(q - dq)) / (2 * h)
        np.testing.assert_allclose(f[:, axis], fd, rtol=5e-2, atol=5e-2)


def test_force_matches_numpy_reference():
    field = FieldConfig()
    rng = np.random.default_rng(2)
    q, att, att_w, rep, rep_w = scene(rng, n=4, k=2, j=6)
    f = np.asarray(
        force(*(jnp.asarray(x, jnp.float32) for x in (q, att, att_w, rep, rep_w)), field)
    )
    for i in range(4):
        ref = force_reference(
            q[i],
            att[i],
            att_w[i],
            rep,
            rep_w[i],
            field.epsilon,
            field.eta,
            field.gamma0,
            field.quad_radius,
        )
        np.testing.assert_allclose(f[i], ref, rtol=1e-3, atol=1e-3)
        assert int(greedy_action(jnp.asarray(f[i : i + 1]), field)[0]) == best_action_reference(
            f[i]
        )


def test_repulsion_is_zero_outside_range_and_pushes_away_inside():
    field = FieldConfig(gamma0=30.0)
    q = jnp.array([[100.0, 100.0]])
    none = jnp.zeros((1, 0, 2))
    w0 = jnp.zeros((1, 0))
    far = force(q, none, w0, jnp.array([[100.0, 131.0]]), jnp.ones((1, 1)), field)
    np.testing.assert_allclose(np.asarray(far), 0.0)
    near = force(q, none, w0, jnp.array([[100.0, 110.0]]), jnp.ones((1, 1)), field)
    assert float(near[0, 1]) < 0 and abs(float(near[0, 0])) < 1e-6


def test_greedy_action_follows_the_field_and_stays_when_flat():
    field = FieldConfig()
    f = jnp.array([[0.0, 3.0], [0.0, -3.0], [-3.0, 1.0], [3.0, -1.0], [0.0, 0.0]])
    assert greedy_action(f, field).tolist() == [1, 2, 3, 4, 0]


def test_noise_settings():
    field = FieldConfig()
    f = jnp.tile(jnp.array([[3.0, 0.0]]), (2000, 1))
    key = jax.random.key(0)
    assert (np.asarray(choose_action(key, f, field, NoiseConfig())) == 4).all()
    eps = np.asarray(choose_action(key, f, field, NoiseConfig("epsilon", 0.5)))
    # With prob 0.5 a uniform action (which is "right" a fifth of the time).
    assert 0.5 < (eps == 4).mean() < 0.7
    hot = np.asarray(choose_action(key, f, field, NoiseConfig("boltzmann", 0.2)))
    cold = np.asarray(choose_action(key, f, field, NoiseConfig("boltzmann", 0.01)))
    assert (cold == 4).mean() > (hot == 4).mean() > 0.5
    same = np.asarray(choose_action(key, f, field, NoiseConfig("epsilon", 0.5)))
    np.testing.assert_array_equal(eps, same)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: NoiseConfig("gauss", 0.1), "noise"),
        (lambda: NoiseConfig("epsilon", 1.5), "noise_level"),
        (lambda: NoiseConfig("boltzmann", 0.0), "noise_level"),
        (lambda: FieldConfig(repulsion="cubic"), "repulsion"),
        (lambda: FieldConfig(eta=-1.0), "eta"),
    ],
)
def test_bad_settings_name_the_field(make, field):
    with pytest.raises(LfgError) as e:
        make()
    assert e.value.field == field
