import json
from pathlib import Path

import numpy as np
import pytest

from lfg.experiments.backend import LocalBackend, RayBackend
from lfg.experiments.reproduce import ReproduceConfig, Sizes, reproduce
from lfg.experiments.tasks import run_policy_job

TINY = Sizes(
    train_games=8,
    table1_games=2,
    table1_stride=50,
    fig7_tasks=1,
    adversarial_games=2,
    cooperative_games=2,
    table2_players=(3,),
    table3_goals=(1,),
    table4_goals=(2,),
    real_window=20.0,
    real_max_games=1,
    real_scenes=("zara01",),
    max_steps=60,
)
ETH = Path(__file__).resolve().parents[3] / "shared" / "data" / "eth-ucy"


def test_short_reproduction_writes_every_section(tmp_path):
    cfg = ReproduceConfig(
        out=tmp_path,
        use_shipped_model=True,
        sizes_override=TINY,
        eth_ucy=ETH if ETH.is_dir() else None,
    )
    res = reproduce(cfg)
    md = (tmp_path / "report.md").read_text()
    for title in (
        "Fig. 5",
        "Table I",
        "Real pedestrians",
        "Fig. 7",
        "Table II",
        "Table III",
        "Table IV",
        "Fig. 8",
        "Fig. 9",
    ):
        assert title in md, title
    for f in (
        "report.html",
        "results.json",
        "fig5.png",
        "fig7.png",
        "fig8.png",
        "fig9_adversarial.gif",
        "fig10_cooperative.gif",
    ):
        assert (tmp_path / f).stat().st_size > 0, f
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["table1"]["rows"][0]["paper"] is not None
    cells = res["tables"]["cells"]
    assert {c["kind"] for c in cells.values()} == {"adversarial", "cooperative"}
    assert "<script" not in (tmp_path / "report.html").read_text()
    # A second run resumes: every section comes from its cache, with the same numbers.
    again = reproduce(cfg)
    assert again["table1"] == res["table1"] and again["tables"] == res["tables"]


def test_ray_backend_gives_the_local_results():
    jobs = [
        ("cooperative", 3, 2, 3, 7, "to_target_goal", None, 20, 80),
        ("adversarial", 3, 2, 3, 7, "random", None, 20, 80),
    ]
    local = LocalBackend().map(run_policy_job, jobs)
    ray = pytest.importorskip("ray")
    backend = RayBackend(num_cpus=2)
    try:
        remote = backend.map(run_policy_job, jobs)
    finally:
        backend.close()
    assert not ray.is_initialized()
    assert remote == local
    assert np.asarray(local[0]["game_time"]).shape == (3,)
