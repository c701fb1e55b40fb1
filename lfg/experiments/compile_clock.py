"""Seconds this process has spent tracing, lowering and compiling programs (jax.monitoring),
and how many programs it traced.

One listener per process, registered on first use (jax.monitoring cannot unregister one);
a caller takes the difference of two `compile_seconds()` readings around its work.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import jax

# jax.monitoring's duration events of a compile (jax._src.dispatch).
EVENTS = {
    "/jax/core/compile/jaxpr_trace_duration": "trace_s",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
    "/jax/core/compile/backend_compile_duration": "compile_s",
}

_TOTALS: defaultdict[str, float] | None = None
_TRACES = 0


def _on(event: str, duration: float, **_: Any) -> None:
    global _TRACES
    if _TOTALS is not None and event in EVENTS:
        _TOTALS[EVENTS[event]] += duration
        _TRACES += event == "/jax/core/compile/jaxpr_trace_duration"


def compile_seconds() -> dict[str, float]:
    """Totals so far in this process: trace_s, lower_s and compile_s (XLA)."""
    global _TOTALS
    if _TOTALS is None:
        _TOTALS = defaultdict(float)
        jax.monitoring.register_event_duration_secs_listener(_on)
    return {k: _TOTALS[k] for k in EVENTS.values()}


def traces() -> int:
    """Programs traced so far in this process (counted from the first `compile_seconds` or
    `traces` call). Unlike seconds, the count does not depend on the machine's load, nor on
    whether XLA's compile was read back from a persistent cache."""
    compile_seconds()
    return _TRACES


def seconds_since(before: dict[str, float]) -> dict[str, float]:
    """What `compile_seconds()` has added since the reading `before`."""
    now = compile_seconds()
    return {k: now[k] - before.get(k, 0.0) for k in now}


__all__ = ["EVENTS", "compile_seconds", "seconds_since", "traces"]
