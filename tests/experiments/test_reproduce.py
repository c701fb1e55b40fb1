import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lfg.experiments.backend import LocalBackend, RayBackend
from lfg.experiments.reproduce import ReproduceConfig, Sizes, reproduce
from lfg.experiments.tasks import run_policy_job

PAPER_SECTIONS = ("training", "table1", "real", "fig7", "tables", "animations")

TINY = Sizes(
    train_games=8,
    table1_games=2,
    table1_stride=50,
    table1_players=(4,),  # both models' rows, in 2 jobs of Table I's 6
    fig7_tasks=1,
    adversarial_games=2,
    cooperative_games=2,
    table2_players=(4,),
    table3_goals=(2,),  # the 4:2 cell is in Table II and Table III: two cells in all
    table4_goals=(2,),
    real_window=20.0,
    real_max_games=1,
    real_scenes=("zara01",),
    max_steps=60,
    claims_adversarial_games=2,
    claims_cooperative_games=2,
    claims_edge_tasks=1,
    claims_presets=("default", "v1"),
    sweeps=("follow_goal_share",),
)
ETH = Path(__file__).resolve().parents[3] / "shared" / "data" / "eth-ucy"


def test_short_reproduction_writes_every_section(tmp_path):
    cfg = ReproduceConfig(
        out=tmp_path,
        use_shipped_model=True,
        sizes_override=TINY,
        eth_ucy=ETH if ETH.is_dir() else None,
        # Its own compile cache, empty: the run's shared one could hold every program of
        # the tables, and their compile seconds are asserted below.
        compile_cache=str(tmp_path / "xla"),
        xla_opt_level=None,  # the workers compile at the suite's level (tests/conftest.py)
    )
    res = reproduce(cfg, PAPER_SECTIONS)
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
    rows = saved["table1"]["rows"]
    assert [r["train"] for r in rows] == ["2 players, simulated", "3 players, simulated"]
    assert all(r["test"] == "4 players, simulated" and r["paper"] is not None for r in rows)
    cells = res["tables"]["cells"]
    assert set(cells) == {"adversarial:4:2", "cooperative:4:2"}
    # Our rows are played on the same games beside the paper's, each in its own tasks.
    for c in cells.values():
        assert "LFG_plan_closest" in c["summary"]
        assert "lead_from_ahead" in c["summary"]
        assert "LFG_plan_closest - LFG_closest_pursuer" in c["paired"]
    assert set(res["fig7"]) >= {"LFG", "random", "LFG_plan_edge", "lead_from_ahead"}
    assert "LFG_plan_closest (ours, not the paper's)" in md and "LFG_plan_edge - LFG " in md
    assert "<script" not in (tmp_path / "report.html").read_text()
    # Where the time went: each section's jobs, and the part of them spent compiling.
    assert "Where the time went" in md
    assert 0 < res["tables"]["jobs_compile_s"] <= res["tables"]["jobs_s"]
    # A second run resumes: every section comes from its cache, with the same numbers.
    again = reproduce(cfg, PAPER_SECTIONS)
    assert again["table1"] == res["table1"] and again["tables"] == res["tables"]


def fake_policy_job(kind, n, m, games, seed, policy, model, k, steps, humans=None, planner=None):
    """A stand-in for a played job: per-game results that depend on every argument."""
    rng = np.random.default_rng(
        abs(hash((kind, n, m, seed, policy, str(humans), str(planner)))) % 2**32
    )
    bonus = 40 if policy.startswith("LFG") else 0
    return {
        "game_time": (rng.integers(100, 300, games) + bonus).tolist(),
        "success": (rng.random(games) < (0.5 if bonus else 0.3)).tolist(),
        "captured": [0] * games,
    }


def fake_cell_job(kind, n, m, games, seed, policies, model, k, steps, humans=None):
    """`run_cell_job` made of `fake_policy_job`s."""
    return [
        fake_policy_job(kind, n, m, games, seed, p, model, k, steps, humans, pl)
        for p, pl in policies
    ]


SWEEP_SIZES: list[int] = []


def fake_sweep_job(kind, n, m, games, seed, policies, model, k, steps, sweep):
    """`run_sweep_job` made of `fake_cell_job`s (and the sizes of the sweeps it was given)."""
    SWEEP_SIZES.append(len(sweep))
    return [fake_cell_job(kind, n, m, games, seed, policies, model, k, steps, h) for h in sweep]


def fake_edge_job(model, n_tasks, seed, steps, humans, k, extra=()):
    rng = np.random.default_rng(seed)
    out = {"LFG": (rng.random(n_tasks) + 1).tolist(), "random": rng.random(n_tasks).tolist()}
    for i, name in enumerate(extra):
        out[name] = (rng.random(n_tasks) + 2 - i).tolist()
    return out


def fake_edge_sweep_job(model, n_tasks, seed, steps, sweep, k, extra=()):
    """`run_edge_sweep_job` made of `fake_edge_job`s."""
    return [fake_edge_job(model, n_tasks, seed, steps, h, k, extra) for h in sweep]


def test_claims_ablations_and_sensitivity_sections_fill_one_report(tmp_path, monkeypatch):
    import lfg.experiments.claims as claims
    import lfg.experiments.tasks as tasks

    monkeypatch.setattr(tasks, "run_cell_job", fake_cell_job)
    monkeypatch.setattr(tasks, "run_sweep_job", fake_sweep_job)
    monkeypatch.setattr(claims, "run_edge_job", fake_edge_job)
    monkeypatch.setattr(claims, "run_edge_sweep_job", fake_edge_sweep_job)
    sizes = replace(TINY, claims_edge_tasks=5, claims_adversarial_games=8)
    cfg = ReproduceConfig(out=tmp_path, use_shipped_model=True, sizes_override=sizes)
    res = reproduce(cfg, ("ablations", "claims"))
    assert set(res["claims"]["presets"]) == {"default", "v1"}
    v = res["claims"]["presets"]["v1"]["verdicts"]
    assert set(v) == {"adversarial", "cooperative", "edge", "blocking", "planner"}
    assert v["edge"]["holds"]
    # The fake LFG_plan_edge has the highest w_ir of every robot on every task.
    planner = {c["cell"]: c for c in v["planner"]["cells"]}
    assert set(planner) == {"adversarial:4:2", "cooperative:4:2", "cooperative:4:5", "edge"}
    assert planner["edge"]["beats_all"] and planner["edge"]["policy"] == "LFG_plan_edge"
    assert set(planner["edge"]["tests"]) == {"LFG", "random", "lead_from_ahead"}
    assert set(res["ablations"]["cells"]) == {"adversarial:4:2", "cooperative:4:3"}
    md = (tmp_path / "report.md").read_text()
    assert "claims under other human models" in md and "ablations" in md
    assert "sensitivity" not in res and "Sensitivity of" not in md  # only when asked for
    # The sweep joins the same report, beside the cached sections.
    sens = reproduce(cfg, ("sensitivity",))
    points = sens["sensitivity"]["sweeps"][0]["points"]
    assert [p["value"] for p in points] == [0.25, 0.5, 0.75]
    assert sum(p["default"] for p in points) == 1
    # The default and both other points share a structure: each cell job plays all three.
    assert SWEEP_SIZES and set(SWEEP_SIZES) == {3}
    assert "claims" in sens and (tmp_path / "sensitivity.png").stat().st_size > 0
    md = (tmp_path / "report.md").read_text()
    assert "Sensitivity of" in md and "follow_goal_share: [" in md


def test_claims_presets_of_one_structure_play_as_one_sweep(tmp_path, monkeypatch):
    import lfg.experiments.claims as claims
    import lfg.experiments.tasks as tasks
    from lfg.humans.presets import load_humans

    monkeypatch.setattr(tasks, "run_cell_job", fake_cell_job)
    monkeypatch.setattr(tasks, "run_sweep_job", fake_sweep_job)
    monkeypatch.setattr(claims, "run_edge_job", fake_edge_job)
    monkeypatch.setattr(claims, "run_edge_sweep_job", fake_edge_sweep_job)
    # Only a number differs from the default: one structure, one sweep of two.
    mine = tmp_path / "mine.json"
    h = claims.with_setting(load_humans("default").to_dict(), "follow_goal_share", 0.4)
    mine.write_text(json.dumps(h))
    SWEEP_SIZES.clear()
    sizes = replace(TINY, claims_presets=("default", "v1", str(mine)))
    cfg = ReproduceConfig(out=tmp_path / "a", use_shipped_model=True, sizes_override=sizes)
    got = reproduce(cfg, ("claims",))["claims"]["presets"]
    assert SWEEP_SIZES and set(SWEEP_SIZES) == {2}
    assert got["default"]["cells"] != got[str(mine)]["cells"]  # each its own games
    # Each preset's results are the ones it gets when played alone.
    alone = replace(TINY, claims_presets=("default", "v1"))
    cfg = ReproduceConfig(out=tmp_path / "b", use_shipped_model=True, sizes_override=alone)
    ref = reproduce(cfg, ("claims",))["claims"]["presets"]
    for name in ("default", "v1"):  # as JSON: a test of two equal games has p = NaN
        assert json.dumps(got[name], sort_keys=True) == json.dumps(ref[name], sort_keys=True)


def test_ray_backend_gives_the_local_results():
    # One worker and two jobs of one program: each job compiles it (a job ends by clearing
    # JAX's caches), and the results come back in the jobs' order.
    jobs = [("cooperative", 3, 2, 2, seed, "to_target_goal", None, 20, 150) for seed in (7, 8)]
    local = LocalBackend().map(run_policy_job, jobs)
    ray = pytest.importorskip("ray")
    backend = RayBackend(num_cpus=1)
    try:
        remote = backend.map(run_policy_job, jobs)
    finally:
        backend.close()
    assert not ray.is_initialized()
    assert remote == local and local[0] != local[1]
    assert np.asarray(local[0]["game_time"]).shape == (2,)


def test_the_runs_own_model_is_checked_on_the_tables_and_ablations_reuse_their_rows(
    tmp_path, monkeypatch
):
    import lfg.experiments.claims as claims
    import lfg.experiments.tasks as tasks
    from lfg.experiments.reproduce import Run, section_ablations, section_claims

    calls = []

    def counting_job(*args):
        calls.extend((*args[:5], p, pl) for p, pl in args[5])  # one call per policy run
        return fake_cell_job(*args)

    monkeypatch.setattr(tasks, "run_cell_job", counting_job)
    monkeypatch.setattr(claims, "run_edge_job", fake_edge_job)
    monkeypatch.setattr(claims, "run_edge_sweep_job", fake_edge_sweep_job)
    sizes = replace(TINY, claims_presets=("default",))
    run = Run(ReproduceConfig(out=tmp_path, use_shipped_model=True, sizes_override=sizes))
    pols = {
        "adversarial": (
            "LFG_closest_pursuer",
            "LFG_influential_pursuer",
            "random",
            "to_one_pursuer",
            "to_farthest_goal",
        ),
        "cooperative": (
            "LFG_closest_pursuer",
            "LFG_influential_pursuer",
            "random",
            "to_target_goal",
            "to_goal_farthest_player",
        ),
    }
    cells = {}
    for kind, n, m in (
        ("adversarial", 4, 2),
        ("adversarial", 3, 2),
        ("cooperative", 4, 3),
        ("cooperative", 4, 5),
    ):
        raw = {p: fake_policy_job(kind, n, m, 12, 1, p, None, 20, 60) for p in pols[kind]}
        cells[f"{kind}:{n}:{m}"] = {
            "kind": kind,
            "n": n,
            "m": m,
            "raw": raw,
            "summary": {"random": {"n": 12}},
        }
    run.results = {
        "tables": {"cells": cells},
        "fig7": {"LFG": {"per_task": [0.8, 0.7, 0.9]}, "random": {"per_task": [0.1, 0.2, 0.1]}},
    }
    res = run.complete(section_claims(run))
    assert res["sources"] == {"default": "tables"} and not calls
    assert len(res["presets"]["default"]["verdicts"]["adversarial"]["cells"]) == 2
    abl = run.complete(section_ablations(run))
    assert abl["source"] == "tables" and len(calls) == 6  # three variants in two cells
    assert all(c[3] == 12 for c in calls)  # the tables' games and seeds
    row = abl["cells"]["adversarial:4:2"]["rows"]
    assert row["random"] == cells["adversarial:4:2"]["raw"]["random"]


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        (("LFG_plan_closest", "nope"), "unknown robot policy 'nope'"),
        (("LFG_closest_pursuer",), "one of the paper's rows"),
        (("LFG_plan_edge", "LFG_plan_edge"), "twice"),
    ],
)
def test_bad_extra_rows_are_refused_by_name(tmp_path, rows, message):
    from lfg.errors import LfgError

    with pytest.raises(LfgError, match=message) as e:
        ReproduceConfig(out=tmp_path / "run", extra_rows=rows)
    assert e.value.field == "extra_rows" and not (tmp_path / "run").exists()


def test_extra_rows_go_to_the_tasks_they_are_registered_for(tmp_path):
    cfg = ReproduceConfig(out=tmp_path)
    assert cfg.rows_for("adversarial") == ("LFG_plan_closest", "lead_from_ahead")
    assert cfg.rows_for("cooperative") == ("LFG_plan_closest", "lead_from_ahead")
    assert cfg.rows_for("edge") == ("LFG_plan_edge", "lead_from_ahead")
    assert ReproduceConfig(out=tmp_path, extra_rows=()).rows_for("edge") == ()


def test_an_unknown_backend_is_refused_before_anything_runs(tmp_path, monkeypatch):
    from lfg.errors import LfgError
    from lfg.experiments.backend import ProcessBackend, make_backend

    with pytest.raises(LfgError, match="backend.*allowed.*auto.*local.*process.*ray"):
        ReproduceConfig(out=tmp_path, backend="gpu")
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    assert isinstance(make_backend("auto"), ProcessBackend)
    monkeypatch.setattr("os.cpu_count", lambda: 1)
    assert isinstance(make_backend("auto"), LocalBackend)


def test_table1_players_without_a_test_set_of_the_paper_are_refused(tmp_path):
    from lfg.errors import LfgError
    from lfg.experiments.reproduce import Run, section_table1

    sizes = replace(TINY, table1_players=(2, 6))
    run = Run(ReproduceConfig(out=tmp_path, use_shipped_model=True, sizes_override=sizes))
    with pytest.raises(LfgError, match="table1_players.*3, 4, 5"):
        section_table1(run)
