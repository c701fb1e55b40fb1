"""Sharing the pairs that do not involve the varying agent changes nothing."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lfg.model import streaming
from lfg.model.network import ModelConfig, init_params


@pytest.mark.parametrize("agent", [2, 0])
def test_step_variants_equals_step_on_the_stacked_batch(agent):
    params = init_params(ModelConfig(hidden=8, downsample=2), jax.random.PRNGKey(0))
    rng = np.random.default_rng(1)
    # Random heads: the untrained model is exactly uniform, which would prove nothing.
    net = jax.tree.map(lambda x: x + 0.5 * rng.normal(size=x.shape).astype(np.float32), params.net)
    params = type(params)(net, params.norm, params.config)
    n, g, a, m, t = 5, 2, 3, 2, 7
    base = rng.uniform(100, 400, (t, g, a, 2)).astype(np.float32)
    pos = np.broadcast_to(base, (n,) + base.shape).copy()  # (N, T, G, A, 2)
    pos[:, :, :, agent] += rng.normal(0, 20, (n, t, g, 2)).astype(np.float32)
    pos = jnp.asarray(pos.transpose(1, 0, 2, 3, 4).reshape(t, n * g, a, 2))
    goals = jnp.asarray(np.tile(rng.uniform(50, 450, (g, m, 2)), (n, 1, 1)), jnp.float32)
    present = jnp.ones((n * g, a), bool)
    alive = jnp.ones((n * g, m), bool).at[0::g, 1].set(False)  # game 0 of every variant
    s_full = s_var = streaming.init_stream(params, goals, a)
    step_v = eqx.filter_jit(streaming.step_variants)
    for k in range(t):
        s_full, w_full = streaming.step(params, s_full, pos[k], present, alive)
        s_var, w_var = step_v(params, s_var, pos[k], present, alive, agent, n)
        np.testing.assert_allclose(np.asarray(w_var), np.asarray(w_full), atol=1e-5)
    np.testing.assert_allclose(np.asarray(s_var.lstm.h_pp), np.asarray(s_full.lstm.h_pp), atol=1e-5)
    assert float(jnp.abs(w_full[0] - w_full[g]).max()) > 0  # the variants do differ
