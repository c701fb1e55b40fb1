"""Shared tiny fixtures: keep every compilation small (hidden 8, short games)."""

from __future__ import annotations

import sys
from pathlib import Path

import jax
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from toy import toy_dataset  # noqa: E402

from lfg.model.bundle import LeadershipModel  # noqa: E402
from lfg.model.network import ModelConfig, init_params  # noqa: E402
from lfg.model.preprocess import downsample_dataset, fit_normaliser  # noqa: E402


def random_model(cfg: ModelConfig, ds, seed: int = 0, scale: float = 0.5) -> LeadershipModel:
    """An untrained model with random (non-zero) heads, normalised on `ds`."""
    norm = fit_normaliser([downsample_dataset(ds, cfg.downsample)], cfg.features)
    params = init_params(cfg, jax.random.PRNGKey(seed), norm)
    rng = np.random.default_rng(seed)
    net = params.net
    net = jax.tree_util.tree_map(
        lambda x: x + scale * rng.normal(size=x.shape).astype(np.float32), net
    )
    return LeadershipModel(type(params)(net, params.norm, params.config))


@pytest.fixture(scope="session")
def toy2():
    return toy_dataset(n_games=24, n_agents=2, n_goals=2, n_steps=40, seed=0)


@pytest.fixture(scope="session")
def toy3():
    return toy_dataset(n_games=16, n_agents=3, n_goals=2, n_steps=40, seed=1)


@pytest.fixture(scope="session")
def small_cfg():
    return ModelConfig(hidden=8, downsample=4)
