"""Output contract of the pairwise scores, permutation equivariance, streaming."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import random_model
from toy import toy_dataset

from lfg.model import streaming
from lfg.model.network import ModelConfig


@pytest.mark.parametrize(("n_agents", "n_goals"), [(1, 1), (2, 1), (3, 2), (5, 3)])
def test_rows_are_distributions(n_agents, n_goals, small_cfg):
    ds = toy_dataset(n_games=3, n_agents=n_agents, n_goals=n_goals, n_steps=16, seed=n_agents)
    # Make agent 0 leave for a while and goal 0 die midway: both must get probability 0.
    present = ds.agent_present.copy()
    present[:, 4:9, 0] = False
    alive = ds.goal_alive.copy()
    alive[:, 8:, 0] = False
    pos = ds.agent_pos.copy()
    pos[~present] = np.nan  # absent agents' positions must not leak into the scores
    ds = type(ds)(
        **{**ds.__dict__, "agent_present": present, "goal_alive": alive, "agent_pos": pos}
    )
    w = random_model(small_cfg, ds).scores(ds, every_step=False)
    s = w.shape[1]
    assert w.shape == (3, s, n_agents, n_agents + n_goals)
    assert np.isfinite(w).all()
    idx = np.arange(n_agents)
    assert (w[..., idx, idx] == 0).all()
    k = small_cfg.downsample
    times = np.arange(s) * k
    inside = times[None] < ds.length[:, None]  # (G, S)
    absent0 = ~present[:, times, 0] & inside
    dead0 = ~alive[:, times, 0] & inside
    for gi, si in zip(*np.nonzero(absent0), strict=True):
        assert (w[gi, si, :, 0] == 0).all()
    for gi, si in zip(*np.nonzero(dead0), strict=True):
        assert (w[gi, si, :, n_agents] == 0).all()
    # Every in-game row with a valid candidate sums to one.
    cand_ok = np.concatenate([present[:, times], alive[:, times]], -1)  # (G, S, A + M)
    for i in range(n_agents):
        valid = (cand_ok & (np.arange(n_agents + n_goals) != i)).any(-1) & inside
        np.testing.assert_allclose(w[:, :, i].sum(-1)[valid], 1.0, atol=1e-5)


def test_permuting_agents_and_goals_permutes_scores(small_cfg):
    ds = toy_dataset(n_games=2, n_agents=3, n_goals=3, n_steps=24, seed=5)
    model = random_model(small_cfg, ds)
    w = model.scores(ds)
    pa, pg = np.array([2, 0, 1]), np.array([1, 2, 0])
    perm_cols = np.concatenate([pa, 3 + pg])
    ds_p = type(ds)(
        **{
            **ds.__dict__,
            "agent_pos": ds.agent_pos[:, :, pa],
            "agent_present": ds.agent_present[:, :, pa],
            "goal_pos": ds.goal_pos[:, pg],
            "goal_alive": ds.goal_alive[:, :, pg],
            "leader": np.full_like(ds.leader, -1),
        }
    )
    w_p = model.scores(ds_p)
    # New agent a' = old agent pa[a'], new column c' = old column perm_cols[c'].
    expect = w[:, :, pa][:, :, :, perm_cols]
    np.testing.assert_allclose(w_p, expect, atol=1e-5)


def test_streaming_equals_whole_sequence(small_cfg):
    ds = toy_dataset(n_games=3, n_agents=3, n_goals=2, n_steps=30, seed=7)
    present = ds.agent_present.copy()
    present[1, 6:15, 2] = False
    alive = ds.goal_alive.copy()
    alive[0, 20:, 1] = False
    ds = type(ds)(**{**ds.__dict__, "agent_present": present, "goal_alive": alive})
    model = random_model(small_cfg, ds)
    w = model.scores(ds)
    state = model.init_stream(ds.goal_pos, ds.n_agents)
    got = []
    step = eqx.debug.assert_max_traces(streaming.step.__wrapped__, max_traces=1)
    step = eqx.filter_jit(step)
    for t in range(ds.n_steps):
        inside = t < ds.length
        state, wt = step(
            model.params,
            state,
            jnp.asarray(ds.agent_pos[:, t]),
            jnp.asarray(present[:, t] & inside[:, None]),
            jnp.asarray(alive[:, t] & inside[:, None]),
        )
        got.append(np.asarray(wt))
    got = np.stack(got, 1)
    np.testing.assert_allclose(got, w, atol=2e-5)
    assert int(state.t) == ds.n_steps


def test_stream_bundle_api_matches(small_cfg, toy2):
    model = random_model(small_cfg, toy2)
    g = toy2.select(slice(0, 2))
    w = model.scores(g)
    st = model.init_stream(g.goal_pos, g.n_agents)
    for t in range(10):
        st, wt = model.step_stream(st, g.agent_pos[:, t])
        np.testing.assert_allclose(np.asarray(wt), w[:, t], atol=2e-5)


def test_scores_are_causal(small_cfg, toy2):
    model = random_model(small_cfg, toy2)
    g = toy2.select(slice(0, 2))
    w = model.scores(g)
    pos = g.agent_pos.copy()
    pos[:, 20:] += 37.0  # change the future only
    w2 = model.scores(agent_pos=pos, goal_pos=g.goal_pos, length=g.length)
    k = small_cfg.downsample
    last_safe = (20 // k) * k  # observation at or before t < 20 uses only raw steps < 20
    np.testing.assert_allclose(w2[:, :last_safe], w[:, :last_safe], atol=1e-6)
    assert not np.allclose(w2[:, 24:], w[:, 24:])


def test_model_config_validation():
    from lfg.errors import LfgError

    with pytest.raises(LfgError, match="features"):
        ModelConfig(features=("follower_vel", "bogus"))
    with pytest.raises(LfgError, match="features"):
        ModelConfig(features=())
    with pytest.raises(LfgError, match="hidden"):
        ModelConfig(hidden=0)
