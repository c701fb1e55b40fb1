"""Optional action noise, to simulate humans less tidy than the potential field."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.actions import N_ACTIONS
from lfg.game.params import settings_pytree
from lfg.humans.potential import FieldConfig, action_scores, greedy_action

NOISE_KINDS = ("none", "epsilon", "boltzmann")


@settings_pytree
@dataclass(frozen=True)
class NoiseConfig:
    """How simulated humans deviate from the field's best action.

    Attributes:
        kind: "none"; "epsilon": with probability `level` a uniformly random action;
            "boltzmann": sample an action with probability proportional to
            exp(cos(action, force) / level).
        level: epsilon in [0, 1], or the Boltzmann temperature (> 0).
    """

    kind: Literal["none", "epsilon", "boltzmann"] = "none"
    level: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in NOISE_KINDS:
            raise LfgError("noise", f"must be one of {NOISE_KINDS}, got {self.kind!r}")
        if self.kind == "epsilon" and not 0.0 <= self.level <= 1.0:
            raise LfgError("noise_level", f"epsilon must be in [0, 1], got {self.level!r}")
        if self.kind == "boltzmann" and not self.level > 0.0:
            raise LfgError("noise_level", f"temperature must be > 0, got {self.level!r}")


def choose_action(key: jax.Array, f: jax.Array, field: FieldConfig, noise: NoiseConfig):
    """(N, *B) int32 actions for forces f (N, 2, *B), with the configured noise."""
    a = greedy_action(f, field)
    if noise.kind == "epsilon":
        k1, k2 = jax.random.split(key)
        flip = jax.random.uniform(k1, a.shape) < noise.level
        rand = jax.random.randint(k2, a.shape, 0, N_ACTIONS, jnp.int32)
        a = jnp.where(flip, rand, a)
    elif noise.kind == "boltzmann":
        norm = jnp.sqrt(f[:, 0] ** 2 + f[:, 1] ** 2)
        logits = action_scores(f) / jnp.maximum(norm, 1e-9)[:, None] / noise.level
        a = jax.random.categorical(key, logits, axis=1).astype(jnp.int32)
    return a
