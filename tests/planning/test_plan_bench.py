"""`bench_plan` runs and validates its input (tiny shapes: this is not a timing)."""

from __future__ import annotations

import jax
import pytest

from lfg.errors import LfgError
from lfg.model.network import ModelConfig, init_params
from lfg.planning.bench import bench_plan


def _params():
    return init_params(ModelConfig(hidden=4), jax.random.PRNGKey(0))


@pytest.mark.parametrize("kind", ["adversarial", "cooperative"])
def test_bench_plan_reports_decisions(kind):
    r = bench_plan(_params(), batch_games=2, n_players=4, n_goals=2, kind=kind, repeats=1)
    assert r["decisions_per_s"] > 0 and r["batch_games"] == 2 and r["actions"] == 5
    assert r["decisions_per_s"] == pytest.approx(2 / (r["ms_per_call"] / 1e3))


def test_bench_plan_rejects_bad_input():
    with pytest.raises(LfgError, match="batch_games"):
        bench_plan(_params(), batch_games=0)
    with pytest.raises(LfgError, match="kind"):
        bench_plan(_params(), batch_games=1, kind="edge")
