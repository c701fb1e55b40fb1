import json
import os
import sys
import time
from pathlib import Path

import pytest
from suite_tools import (
    COMPILE_REPORT,
    compile_seconds,
    count_compile,
    report_row,
    suite_opt_level,
)

from lfg.experiments.compile_cache import with_opt_level

# Tests import the NumPy reference as a plain module.
sys.path.insert(0, os.path.dirname(__file__))


# LFG_TEST_COMPILE_CACHE=0: no shared compile cache, every process compiles cold.
SHARED_CACHE = "LFG_TEST_COMPILE_CACHE"

# XLA's optimisation level for the whole run (suite_tools.py, docs/testing.md): set before
# anything computes, so it holds for both workers and every process a test starts.
_flags = with_opt_level(os.environ.get("XLA_FLAGS", ""), suite_opt_level(os.environ))
if _flags:
    os.environ["XLA_FLAGS"] = _flags


@pytest.fixture(scope="session", autouse=True)
def _one_compile_cache_for_the_run(tmp_path_factory):
    """One persistent compile cache for the whole run, in a temporary folder (new each
    run, so every run starts cold; `lfg reproduce`'s default cache too, not ~/.cache).

    Both xdist workers, every job (a job ends by clearing JAX's caches) and every process
    a test starts (CLI, Ray, process backends) read back a program compiled before instead
    of compiling it again. A hit returns the program a fresh compile would
    (tests/experiments/test_same_numbers.py), so no result depends on it.
    """
    base = tmp_path_factory.getbasetemp()
    path = (base.parent if "PYTEST_XDIST_WORKER" in os.environ else base) / "xla"
    os.environ["LFG_COMPILE_CACHE"] = str(path)
    if os.environ.get(SHARED_CACHE, "1") != "0":
        import jax

        from lfg.experiments.compile_cache import enable_compile_cache

        enable_compile_cache(path)
        # Writing a program costs about what compiling a small one does: keep the big ones.
        secs = os.environ.get("LFG_TEST_CACHE_MIN_SECONDS", "0.5")
        os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = secs
        jax.config.update("jax_persistent_cache_min_compile_time_secs", float(secs))


@pytest.fixture(scope="module", autouse=True)
def _free_compiled_programs():
    """Each test module's compiled programs are freed when it ends.

    Every XLA:CPU program holds memory maps of its own. A worker that kept all of its
    programs reached the kernel's limit (`vm.max_map_count`, 65,530 here) three quarters
    into a whole run and crashed inside XLA, compiling or serialising the next program
    (measured: one worker of tests/planning and tests/humans alone held 45,000 maps).
    The run's shared compile cache serves later modules the programs worth keeping.
    """
    yield
    import gc

    import jax

    jax.clear_caches()
    gc.collect()


@pytest.fixture
def cold_compiles(monkeypatch):
    """For a test that measures compiling: the shared compile cache is off in the test
    (and in processes it starts), so what it compiles does not depend on what ran before."""
    import jax
    from jax.experimental.compilation_cache import compilation_cache

    from lfg.experiments.compile_cache import cache_env

    for k in cache_env(Path(".")):
        monkeypatch.delenv(k, raising=False)
    before = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", None)
    compilation_cache.reset_cache()
    try:
        yield
    finally:
        jax.config.update("jax_compilation_cache_dir", before)
        compilation_cache.reset_cache()


# For the tests of the hooks below (tests/test_browser_guard.py).
pytest_plugins = ["pytester"]

# Set by .ci/run: there a missing browser fails the browser tests instead of skipping them.
REQUIRE_BROWSER = "LFG_REQUIRE_BROWSER"
_SKIPPED_BROWSER = pytest.StashKey[dict]()


def missing_browser(binary: str | os.PathLike, environ=os.environ) -> tuple[str, str] | None:
    """None when `binary` exists, else ("fail" or "skip", message).

    "fail" when the environment variable LFG_REQUIRE_BROWSER is set to anything but "" or "0".
    """
    binary = Path(binary)
    if binary.exists():
        return None
    if environ.get(REQUIRE_BROWSER, "") not in ("", "0"):
        return "fail", (
            f"{binary} not found and {REQUIRE_BROWSER}={environ[REQUIRE_BROWSER]} requires "
            "the browser tests to run (.ci/run installs Debian's chromium with apt-get)"
        )
    return "skip", f"{binary} not found"


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "browser(binary, reason=''): drives the browser at `binary`; skipped when it is "
        f"missing, failed instead when {REQUIRE_BROWSER}=1",
    )
    config.stash[_SKIPPED_BROWSER] = {}


def _browser(item):
    mark = item.get_closest_marker("browser")
    if mark is None:
        return None
    return missing_browser(mark.args[0]), mark.kwargs.get("reason", "")


def pytest_runtest_setup(item):
    found = _browser(item)
    if found is None or found[0] is None:
        return
    (action, message), reason = found
    if action == "skip":
        item.config.stash[_SKIPPED_BROWSER][item.nodeid] = message
        pytest.skip(f"{message}: {reason}" if reason else message)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_call(item):
    # Fails in the call phase (a FAILED test, not a setup ERROR); fixtures are cheap here.
    found = _browser(item)
    if found is not None and found[0] is not None and found[0][0] == "fail":
        pytest.fail(found[0][1], pytrace=False)


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    skipped = config.stash.get(_SKIPPED_BROWSER, {})
    if not skipped:
        return
    terminalreporter.section("browser tests skipped", sep="!", red=True, bold=True)
    for message in sorted(set(skipped.values())):
        ids = sorted(n for n, m in skipped.items() if m == message)
        terminalreporter.write_line(
            f"browser tests skipped: {message} ({len(ids)} test{'s' * (len(ids) != 1)}: "
            f"{', '.join(ids)}); install it (Debian: apt-get install chromium, as .ci/run "
            f"does), or set {REQUIRE_BROWSER}=1 to make this a failure",
            red=True,
            bold=True,
        )


# LFG_TEST_COMPILE_REPORT=DIR: each worker writes DIR/<worker>.jsonl, one line per test with
# the seconds it spent tracing, lowering and compiling, by function (for trimming the suite;
# `python tests/compile_report.py DIR` sums them).
if os.environ.get(COMPILE_REPORT):
    import jax.monitoring

    jax.monitoring.register_event_duration_secs_listener(count_compile)

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(item, nextitem):
        compile_seconds.clear()
        t0 = time.perf_counter()
        yield
        row = report_row(item.nodeid, time.perf_counter() - t0)
        out = Path(os.environ[COMPILE_REPORT])
        out.mkdir(parents=True, exist_ok=True)
        worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
        with open(out / f"{worker}.jsonl", "a") as f:
            f.write(json.dumps(row) + "\n")
