"""The suite's own settings (tests/conftest.py): XLA's optimisation level, the compile report."""

import json
import os

import compile_report
import jax
import jax.numpy as jnp
import pytest
import suite_tools
from jax._src import monitoring


def test_a_compile_is_counted_under_its_function_name():
    suite_tools.compile_seconds.clear()
    monitoring.register_event_duration_secs_listener(suite_tools.count_compile)
    try:

        def a_function_only_this_test_compiles(x):
            return jnp.sin(x) * 3.0 + 1.0

        jax.jit(a_function_only_this_test_compiles)(jnp.arange(7.0)).block_until_ready()
    finally:
        monitoring.unregister_event_duration_listener(suite_tools.count_compile)
    got = {k: v for k, v in suite_tools.compile_seconds.items() if "only_this_test" in k[1]}
    assert {kind for kind, _ in got} >= {"trace", "lower", "compile"}
    assert all(v > 0 for v in got.values())
    row = suite_tools.report_row("t", 9.0)
    suite_tools.compile_seconds.clear()
    (fun,) = [f for f in row["by_fun"] if "only_this_test" in f]
    assert row["by_fun"][fun] == got[("compile", fun)] and row["compile"] >= row["by_fun"][fun]
    assert row["test"] == "t" and row["wall"] == 9.0


def test_the_report_sums_tests_and_ranks_functions(tmp_path, capsys):
    rows = [
        {"test": "a", "wall": 3.0, "compile": 2.0, "trace": 1.0, "by_fun": {"jit(f)": 2.0}},
        {"test": "b", "wall": 5.0, "compile": 4.0, "by_fun": {"jit(f)": 1.0, "jit(g)": 3.0}},
    ]
    (tmp_path / "gw0.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    compile_report.main(str(tmp_path), 5)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("2 tests; wall 8 s, trace 1 s, lower 0 s, compile 6 s")
    tests = [line.split()[-1] for line in out if line.endswith(("  a", "  b"))]
    assert tests == ["b", "a"]  # most compiling first
    funs = [line.split() for line in out if "jit(" in line]
    assert funs == [["3.0", "2", "jit(f)"], ["3.0", "1", "jit(g)"]]  # seconds, tests, name


def test_the_suite_compiles_at_its_level_and_refuses_other_values(monkeypatch):
    level = os.environ.get(suite_tools.OPT_LEVEL, "0")
    flag = "--xla_backend_optimization_level"
    if level != "keep":  # keep: XLA_FLAGS is the caller's
        assert f"{flag}={level}" in os.environ["XLA_FLAGS"].split()
    name = suite_tools.OPT_LEVEL
    assert suite_tools.suite_opt_level({}) == 0
    assert suite_tools.suite_opt_level({name: "keep"}) is None
    assert suite_tools.suite_opt_level({name: "2"}) == 2
    with pytest.raises(pytest.UsageError, match=name):
        suite_tools.suite_opt_level({name: "fast"})
