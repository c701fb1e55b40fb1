"""Speed benchmarks: training steps per second and streaming score updates per second.

Both run on synthetic random-walk games (speed does not depend on the values), so they
need no simulator. Numbers on a shared 2-core CPU are noisy: run them on a quiet machine
and compare runs made in the same session.
"""

from __future__ import annotations

import math
import time
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from lfg.model import streaming
from lfg.model.network import ModelConfig, init_params, zero_lstm_state
from lfg.model.train import TrainConfig, make_optimizer, make_train_step


def _random_walks(rng: np.random.Generator, n_games: int, n_obs: int, n_agents: int, k: int):
    start = rng.uniform(50, 450, (n_games, 1, n_agents, 2))
    steps = rng.normal(0, k / 2, (n_games, n_obs, n_agents, 2)).cumsum(1)
    return np.clip(start + steps, 0, 500).astype(np.float32)


def bench_train(
    config: TrainConfig | None = None,
    n_agents: int = 2,
    n_goals: int = 2,
    n_obs: int | None = None,
    steps: int = 10,
    seed: int = 0,
) -> dict[str, Any]:
    """Time jitted training steps at the shapes of `config` (default: the paper recipe).

    Args:
        n_obs: sequence length in observations; default a full 1000-step game
            (ceil(1001 / downsample)). Real batches are cut to their length bucket, so
            this is the worst case.
        steps: timed steps (after one compiling step).
    Returns steps_per_s, ms_per_step, compile_s, the shapes, and hours_per_100k_steps.
    """
    cfg = TrainConfig() if config is None else config
    k = cfg.downsample
    if n_obs is None:
        # truncated BPTT: a chunk plus the observation before it; else a full game
        n_obs = cfg.tbptt + 1 if cfg.tbptt else math.ceil(1001 / k)
    rng = np.random.default_rng(seed)
    b = cfg.batch_size
    pos = _random_walks(rng, b, n_obs, n_agents, k)
    batch = (
        jnp.asarray(pos),
        jnp.ones((b, n_obs, n_agents), bool),
        jnp.asarray(rng.uniform(50, 450, (b, n_goals, 2)).astype(np.float32)),
        jnp.ones((b, n_obs, n_goals), bool),
        jnp.asarray(rng.integers(1, n_agents + n_goals, (b, n_obs, n_agents)).astype(np.int16)),
        jnp.zeros((b, 1), jnp.int32),
    )
    mcfg = cfg.model_config
    params = init_params(mcfg, jax.random.PRNGKey(seed))
    opt = make_optimizer(cfg)
    opt_state = opt.init(params.net)
    step = make_train_step(opt, mcfg, max_traces=1)
    net = params.net
    extra = ()
    if cfg.tbptt:
        lstm = zero_lstm_state((b, 1), n_agents - 1, n_goals, cfg.hidden)
        extra = (lstm, jnp.zeros(b, bool))
    t0 = time.perf_counter()
    net, opt_state, loss, _ = step(net, params.norm, opt_state, batch, *extra)
    loss.block_until_ready()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(steps):
        net, opt_state, loss, _ = step(net, params.norm, opt_state, batch, *extra)
    loss.block_until_ready()
    dt = (time.perf_counter() - t0) / steps
    return {
        "steps_per_s": 1.0 / dt,
        "ms_per_step": dt * 1e3,
        "compile_s": compile_s,
        "hours_per_100k_steps": dt * 1e5 / 3600,
        "batch_size": b,
        "n_obs": n_obs,
        "pairs_per_step": b * (n_agents - 1 + n_goals),
        "hidden": cfg.hidden,
        "downsample": k,
        "tbptt": cfg.tbptt,
        "device": jax.devices()[0].device_kind,
    }


def bench_infer(
    batch_games: int = 256,
    n_agents: int = 6,
    n_goals: int = 4,
    steps: int = 50,
    config: ModelConfig | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Time streaming score updates (`streaming.observe`: one observation of every game).

    Returns updates_per_s (game observations scored per second: each updates all
    A x (A - 1 + M) pairs of a game), pair_updates_per_s, calls_per_s, ms_per_call.
    """
    cfg = ModelConfig() if config is None else config
    params = init_params(cfg, jax.random.PRNGKey(seed))
    rng = np.random.default_rng(seed)
    pos = jnp.asarray(_random_walks(rng, batch_games, steps + 1, n_agents, cfg.downsample))
    goals = jnp.asarray(rng.uniform(50, 450, (batch_games, n_goals, 2)).astype(np.float32))
    present = jnp.ones((batch_games, n_agents), bool)
    alive = jnp.ones((batch_games, n_goals), bool)
    state = streaming.init_stream(params, goals, n_agents)
    t0 = time.perf_counter()
    state, w = streaming.observe(params, state, pos[:, 0], present, alive)
    w.block_until_ready()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for t in range(steps):
        state, w = streaming.observe(params, state, pos[:, t + 1], present, alive)
    w.block_until_ready()
    dt = (time.perf_counter() - t0) / steps
    pairs = n_agents * (n_agents - 1 + n_goals)
    return {
        "updates_per_s": batch_games / dt,
        "pair_updates_per_s": batch_games * pairs / dt,
        "calls_per_s": 1.0 / dt,
        "ms_per_call": dt * 1e3,
        "compile_s": compile_s,
        "batch_games": batch_games,
        "n_agents": n_agents,
        "n_goals": n_goals,
        "hidden": cfg.hidden,
        "device": jax.devices()[0].device_kind,
    }
