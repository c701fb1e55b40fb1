"""Settings of the test run itself, used by tests/conftest.py (a plain module: pytest
registers every conftest.py under one name, so tests cannot import conftest's own)."""

from __future__ import annotations

import os
from collections.abc import Mapping

import pytest

from lfg.experiments.compile_cache import OPT_LEVELS

# XLA's backend (LLVM) optimisation level for the whole run. Nearly all of the suite's time
# is compiling; at level 0 a program compiles about a third faster and runs about 3.5
# times slower, and the suite takes a quarter less time with the same results
# (docs/testing.md). "keep" leaves XLA_FLAGS alone (XLA's default, level 2); 1-3 set that
# level.
OPT_LEVEL = "LFG_TEST_XLA_OPT_LEVEL"


def suite_opt_level(environ: Mapping[str, str] = os.environ) -> int | None:
    """The level `environ[OPT_LEVEL]` names (default 0), None for "keep"; else a usage
    error naming the variable."""
    value = environ.get(OPT_LEVEL, "0")
    if value == "keep":
        return None
    allowed = [str(level) for level in OPT_LEVELS]
    if value not in allowed:
        raise pytest.UsageError(
            f"{OPT_LEVEL} must be one of {', '.join(allowed)} or keep, got {value!r}"
        )
    return int(value)


# LFG_TEST_COMPILE_REPORT=DIR: the run's compile report (tests/conftest.py writes it,
# tests/compile_report.py sums it).
COMPILE_REPORT = "LFG_TEST_COMPILE_REPORT"
_COMPILE_EVENTS = {
    "/jax/core/compile/jaxpr_trace_duration": "trace",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower",
    "/jax/core/compile/backend_compile_duration": "compile",
    "/jax/compilation_cache/cache_retrieval_time_sec": "cache_read",
}
# (kind, function name) -> seconds, since the current test began.
compile_seconds: dict[tuple[str, str], float] = {}


def count_compile(event: str, duration: float, **kw) -> None:
    """A `jax.monitoring` duration listener: adds a compile stage's seconds to
    `compile_seconds` under (trace | lower | compile | cache_read, function name)."""
    kind = _COMPILE_EVENTS.get(event)
    if kind is not None:
        key = (kind, str(kw.get("fun_name", "?")))
        compile_seconds[key] = compile_seconds.get(key, 0.0) + duration


def report_row(test: str, wall: float) -> dict:
    """One test's line of the compile report: its wall seconds, the seconds of each kind in
    `compile_seconds`, and its compile seconds by function (`by_fun`)."""
    kinds: dict[str, float] = {}
    funs: dict[str, float] = {}
    for (kind, fun), s in compile_seconds.items():
        kinds[kind] = kinds.get(kind, 0.0) + s
        if kind == "compile":
            funs[fun] = funs.get(fun, 0.0) + s
    return {"test": test, "wall": wall, **kinds, "by_fun": funs}
