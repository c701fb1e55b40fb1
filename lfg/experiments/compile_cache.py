"""JAX's persistent compilation cache, and XLA's backend optimisation level, for
experiment runs (docs/reproduction.md).

At the paper's sizes most of a run's time is XLA compilation, not play, and the same
programs compile again in each worker process, in later sections (the ablations replay
the tables' LFG programs) and in every re-run. The cache stores each compiled program on
disk under a key of its HLO, compile options, device and JAX version, so a hit returns
exactly the program a fresh compile would: results do not depend on it (tested).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import jax
from jax.experimental.compilation_cache import compilation_cache

from lfg.errors import LfgError

# Every program is kept, the small ones too: a job ends with `jax.clear_caches()`, so
# without the disk cache the hundreds of little eager ops (broadcasts, concatenations) of
# each job compile again in the next (about 0.03-0.1 s each; reading one back is ~ms).
MIN_COMPILE_SECONDS = 0.0

# JAX reads these at import, so spawned worker processes inherit the cache.
_ENV = {
    "JAX_COMPILATION_CACHE_DIR": None,
    "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": str(MIN_COMPILE_SECONDS),
    "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0",
}


def default_cache_dir() -> Path:
    """`$LFG_COMPILE_CACHE`, else `$XDG_CACHE_HOME/lfg/xla`, else `~/.cache/lfg/xla`."""
    env = os.environ.get("LFG_COMPILE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "lfg" / "xla"


def cache_env(path: Path) -> dict[str, str]:
    """The environment variables that give a child process the cache at `path`."""
    return {k: (str(path) if v is None else v) for k, v in _ENV.items()}


def enable_compile_cache(path: Path | str) -> Path:
    """Use the persistent cache at `path` in this process and in processes it spawns.

    Returns the folder (created)."""
    path = Path(path).expanduser().resolve()
    path.mkdir(parents=True, exist_ok=True)
    os.environ.update(cache_env(path))
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    # JAX opens its cache once, at the first compile: make it look again.
    compilation_cache.reset_cache()
    return path


# XLA:CPU's backend (LLVM) optimisation level. XLA's own default is 2; at 1 a reproduction
# compiles about 25 % faster, plays as fast, and gives the same numbers (docs/reproduction.md;
# tests/experiments/test_same_numbers.py plays recorded games at it).
OPT_LEVELS = (0, 1, 2, 3)
_OPT_FLAG = "--xla_backend_optimization_level"


def check_opt_level(level: int | None) -> int | None:
    """`level` if it is one of OPT_LEVELS or None; else LfgError naming `xla_opt_level`."""
    if level is not None and (isinstance(level, bool) or level not in OPT_LEVELS):
        raise LfgError("xla_opt_level", f"must be one of {list(OPT_LEVELS)} or None, got {level!r}")
    return level


def with_opt_level(flags: str, level: int | None) -> str:
    """An `XLA_FLAGS` string with the backend optimisation level set to `level` (any
    earlier setting of it replaced); None: `flags` unchanged."""
    if check_opt_level(level) is None:
        return flags
    kept = [f for f in flags.split() if not f.startswith(_OPT_FLAG + "=")]
    return " ".join([*kept, f"{_OPT_FLAG}={level}"])


@contextmanager
def backend_opt_level(level: int | None) -> Iterator[None]:
    """XLA's backend optimisation level for processes started in the block (None: no
    change); `XLA_FLAGS` is restored afterwards.

    XLA reads `XLA_FLAGS` once, when a process first uses it: the level holds for worker
    processes spawned in the block, and for this one only if it has not computed yet.
    """
    old = os.environ.get("XLA_FLAGS")
    new = with_opt_level(old or "", level)
    if new:
        os.environ["XLA_FLAGS"] = new
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("XLA_FLAGS", None)
        else:
            os.environ["XLA_FLAGS"] = old


_CONFIG = (
    "jax_compilation_cache_dir",
    "jax_persistent_cache_min_compile_time_secs",
    "jax_persistent_cache_min_entry_size_bytes",
)


@contextmanager
def compile_cache(path: Path | str | None) -> Iterator[Path | None]:
    """The persistent cache at `path` (None: no change) for the block; JAX's settings and
    the environment are restored afterwards."""
    if path is None:
        yield None
        return
    env = {k: os.environ.get(k) for k in _ENV}
    config = {k: getattr(jax.config, k) for k in _CONFIG}
    try:
        yield enable_compile_cache(path)
    finally:
        for k, v in env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        for k, v in config.items():
            jax.config.update(k, v)
        compilation_cache.reset_cache()
