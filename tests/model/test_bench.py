"""The benchmarks run and report sane numbers (tiny shapes: this is not a timing)."""

from __future__ import annotations

from lfg.model.bench import bench_infer, bench_train
from lfg.model.network import ModelConfig
from lfg.model.train import TrainConfig


def test_benches_run():
    tr = bench_train(TrainConfig(hidden=4, batch_size=4, tbptt=2), steps=2)
    assert tr["steps_per_s"] > 0 and tr["n_obs"] == 3 and tr["pairs_per_step"] == 12
    inf = bench_infer(batch_games=3, n_agents=3, n_goals=2, steps=3, config=ModelConfig(hidden=4))
    assert inf["updates_per_s"] > 0
    assert (
        abs(inf["pair_updates_per_s"] - 12 * inf["updates_per_s"])
        < 1e-6 * inf["pair_updates_per_s"]
    )
