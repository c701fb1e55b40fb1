"""Searching over sequences of robot actions (receding horizon, macro-actions).

Instead of one action held for k steps (Eq. 2), the planner scores every sequence of
macro-actions, one per segment of the horizon. A macro-action is "stay", a *dash* (one
direction every step, 5 units a step) or a *walk* (one direction once every
`walk_period` steps, about a human's speed: what a robot needs to stay just ahead of a
person it leads, which holding one action cannot do). The scoring is one batched call over
sequences and games; the choice is an argmax per game. The policy executes the first few
actions of the best sequence and plans again (receding horizon).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError
from lfg.planning.plan_lead import LEAD

MACRO_SETS = ("dash", "walk", "both")


def macro_actions(
    kind: str, length: int, walk_period: int = 5, phase: int = 0, lead: bool = False
) -> np.ndarray:
    """(n, length) int32 the macro-actions of a segment: stay, then 4 dashes ("dash"), 4
    walks ("walk") or both ("both", 9 in all), and with `lead` one more row of the
    closed-loop lead macro (`plan_lead.LEAD`). Action codes: 0 stay, 1-4 up, down, left,
    right. A walk moves on the steps i with (i + phase) % walk_period == 0."""
    if kind not in MACRO_SETS:
        raise LfgError("macros", f"unknown macro set {kind!r}; allowed {list(MACRO_SETS)}")
    dirs = np.arange(1, 5, dtype=np.int32)[:, None]
    dash = np.repeat(dirs, length, axis=1)
    walk = np.where((np.arange(length) + phase) % walk_period == 0, dirs, 0).astype(np.int32)
    rows = [np.zeros((1, length), np.int32)]
    rows += [dash] if kind in ("dash", "both") else []
    rows += [walk] if kind in ("walk", "both") else []
    rows += [np.full((1, length), LEAD, np.int32)] if lead else []
    return np.concatenate(rows)


def macro_sequences(
    lengths: tuple[int, ...],
    kinds: tuple[str, ...],
    walk_period: int = 5,
    phase: int = 0,
    lead: bool = False,
) -> jax.Array:
    """(S, sum(lengths)) int32 every sequence of one macro-action per segment.

    lengths: raw steps of each segment; kinds: the macro set of each (`MACRO_SETS`).
    S is the product of the sets' sizes (5 or 9 each, one more with `lead`); row 0 stays
    throughout. phase shifts every walk (`macro_actions`).
    """
    if len(lengths) != len(kinds) or not lengths or min(lengths) < 1:
        raise LfgError("segments", f"need one macro set per segment, got {lengths}, {kinds}")
    sets = [
        macro_actions(k, n, walk_period, phase, lead) for k, n in zip(kinds, lengths, strict=True)
    ]
    rows = [
        np.concatenate([s[i] for s, i in zip(sets, idx, strict=True)])
        for idx in itertools.product(*(range(len(s)) for s in sets))
    ]
    return jnp.asarray(np.stack(rows))


def best_sequence(
    value_fn: Callable[[jax.Array], jax.Array], sequences: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The best of `sequences` (S, k) per game under `value_fn(sequences) -> (S, G)`.

    Returns (index (G,) int32, best sequence (G, k) int32, spread (G,): the best value
    minus the worst, to tell when no sequence matters). Ties go to the lower index.
    """
    value = value_fn(sequences)  # (S, G)
    index = jnp.argmax(value, axis=0).astype(jnp.int32)
    spread = value.max(axis=0) - value.min(axis=0)
    return index, sequences[index], spread
