"""The reproduction's job queue, the compile-cache settings and `lfg bench job`."""

import os

import jax
import pytest

from lfg.errors import LfgError
from lfg.experiments.compile_cache import (
    backend_opt_level,
    compile_cache,
    default_cache_dir,
    with_opt_level,
)
from lfg.experiments.report import Report
from lfg.experiments.reproduce import Jobs, ReproduceConfig, Run, _run_queue, _timed
from lfg.experiments.write_report import _timings


class RecordingBackend:
    """Runs each job at once, and records the order the jobs were submitted in."""

    def __init__(self) -> None:
        self.order: list[tuple] = []

    def submit(self, fn, *args):
        self.order.append(args[1])
        value = fn(*args)

        class Done:
            def result(self):
                return value

        return Done()

    def close(self) -> None:
        pass


def _double(x):
    return 2 * x


def test_the_queue_submits_costliest_first_and_finishes_sections_in_order(tmp_path):
    run = Run(ReproduceConfig(out=tmp_path))
    run._backend = backend = RecordingBackend()
    finished = []

    def finish(name):
        def f(results):
            finished.append(name)
            return {"values": results}

        return f

    queued = [
        ("first", Jobs([(_double, (1,)), (_double, (2,))], finish("first"), [1.0, 5.0])),
        ("second", Jobs([(_double, (3,))], finish("second"), [9.0])),
        ("third", Jobs([(_double, (4,))], finish("third"))),  # no costs: 1 each
    ]
    results = {}
    _run_queue(run, queued, results)
    assert backend.order == [(3,), (2,), (1,), (4,)]
    assert finished == ["first", "second", "third"]
    assert results["first"]["values"] == [2, 4] and results["second"]["values"] == [6]
    assert results["third"]["values"] == [8]
    assert (tmp_path / "sections" / "second.json").exists()
    assert results["first"]["jobs_s"] >= 0 and "wall_s" in results["first"]
    assert results["first"]["n_jobs"] == 2
    assert 0 <= results["first"]["jobs_compile_s"] <= results["first"]["jobs_s"] + 0.1


def _fresh_program(x):
    # A new function object each call: jit compiles it afresh.
    return float(jax.jit(lambda v: v * 3.0 + 1.0)(x))


def test_a_job_reports_the_seconds_it_spent_compiling(cold_compiles):
    out, wall, compiling = _timed(_fresh_program, (2.0,))
    assert out == 7.0
    assert 0 < compiling <= wall
    # Nothing compiled: nothing counted.
    out, wall, compiling = _timed(_double, (2,))
    assert (out, compiling) == (4, 0.0)


def test_the_report_lists_each_sections_job_and_compile_time():
    rep = Report("r")
    results = {
        "fig7": {"wall_s": 30.0, "jobs_s": 20.0, "n_jobs": 1, "jobs_compile_s": 5.0},
        "tables": {"wall_s": 90.0, "jobs_s": 160.0, "n_jobs": 8},  # before compile times
    }
    _timings(rep, results)
    text = rep.markdown()
    assert "Where the time went" in text
    assert "| fig7 | 1 | 20 | 5 (25 %) |" in text
    assert "| tables | 8 | 160 | — |" in text


def test_the_compile_cache_is_set_for_the_block_and_restored_after(tmp_path):
    before = (jax.config.jax_compilation_cache_dir, os.environ.get("JAX_COMPILATION_CACHE_DIR"))
    with compile_cache(tmp_path / "xla") as path:
        assert path == (tmp_path / "xla").resolve() and path.is_dir()
        assert jax.config.jax_compilation_cache_dir == str(path)
        assert os.environ["JAX_COMPILATION_CACHE_DIR"] == str(path)  # for spawned workers
    assert (jax.config.jax_compilation_cache_dir, os.environ.get("JAX_COMPILATION_CACHE_DIR")) == (
        before
    )
    with compile_cache(None) as path:
        assert path is None and jax.config.jax_compilation_cache_dir == before[0]


def test_the_default_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("LFG_COMPILE_CACHE", str(tmp_path / "mine"))
    assert default_cache_dir() == tmp_path / "mine"
    monkeypatch.delenv("LFG_COMPILE_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "lfg" / "xla"


def test_the_compile_cache_is_not_part_of_the_fingerprint(tmp_path):
    a = ReproduceConfig(out=tmp_path, compile_cache=None).fingerprint()
    assert a == ReproduceConfig(out=tmp_path, compile_cache=str(tmp_path)).fingerprint()


def test_the_opt_level_flag_is_set_replaced_and_restored(monkeypatch, capsys):
    flag = "--xla_backend_optimization_level"
    assert with_opt_level("", 1) == f"{flag}=1"
    assert with_opt_level(f"--a=1 {flag}=3 --b", 0) == f"--a=1 --b {flag}=0"
    assert with_opt_level("--a=1", None) == "--a=1"
    with pytest.raises(LfgError) as e:
        with_opt_level("", 7)
    assert e.value.field == "xla_opt_level"
    monkeypatch.setenv("XLA_FLAGS", "--a=1")
    with backend_opt_level(2):
        assert os.environ["XLA_FLAGS"] == f"--a=1 {flag}=2"
    assert os.environ["XLA_FLAGS"] == "--a=1"
    monkeypatch.delenv("XLA_FLAGS")
    with backend_opt_level(1):
        assert os.environ["XLA_FLAGS"] == f"{flag}=1"
    assert "XLA_FLAGS" not in os.environ
    a = ReproduceConfig(out="x", xla_opt_level=None).fingerprint()
    assert a == ReproduceConfig(out="x", xla_opt_level=1).fingerprint()
    with pytest.raises(LfgError) as e:
        ReproduceConfig(out="x", xla_opt_level=4)
    assert e.value.field == "xla_opt_level"
    from lfg.cli.main import main

    assert main(["reproduce", "--xla-opt-level", "fast", "--out", "x"]) == 2
    assert "xla_opt_level" in capsys.readouterr().err


def test_bench_job_profiles_a_planner_job_and_refuses_bad_input(capsys, cold_compiles):
    from lfg.cli.main import main

    for argv, field in (
        (["bench", "job", "--cell", "adversarial:4"], "cells"),
        (["bench", "job", "--policy", "LFG_nobody"], "policy"),
        (["bench", "job", "--games", "0"], "games"),
    ):
        assert main(argv) == 2
        assert field in capsys.readouterr().err
    from lfg.experiments.profile_job import profile_cell_job

    r = profile_cell_job("adversarial", 3, 2, 2, "LFG_closest_pursuer", max_steps=20, repeats=1)
    assert r["steps"] == 20 and r["compile_s"] > 0 and r["trace_s"] > 0
    assert r["wall_s"] >= r["compile_s"] and r["play_s"] > 0
    parts = r["per_step_ms"]
    assert set(parts) == {
        "humans",
        "game",
        "robot",
        "model_game",
        "graph",
        "model_predict",
        "robot_rest",
    }
    assert all(v >= 0 for v in parts.values())
