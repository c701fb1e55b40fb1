"""The interface every simulated-human model implements (a small strategy object).

A model is a frozen (hashable) dataclass of settings; its per-game memory is a separate
pytree (`hstate`), so settings stay apart from state and models can be `jit` static
arguments. A new human model is one new file implementing these three methods.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import jax

from lfg.game.config import GameConfig
from lfg.game.state import GameState


@runtime_checkable
class HumanModel(Protocol):
    """Drives agents 0..n_humans-1 of a game (the robot, if any, is driven elsewhere)."""

    def init(self, key: jax.Array, state: GameState, config: GameConfig) -> Any:
        """The model's memory for a fresh game (any pytree with trailing batch axes)."""
        ...

    def act(
        self, key: jax.Array, hstate: Any, state: GameState, config: GameConfig
    ) -> tuple[jax.Array, Any]:
        """Actions (n_humans, *B) int32 and the updated memory."""
        ...

    def leaders(self, hstate: Any, state: GameState, config: GameConfig) -> jax.Array:
        """(n_humans, *B) int32 ground-truth leader column (agents then goals)."""
        ...
