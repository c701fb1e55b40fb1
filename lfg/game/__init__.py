"""The pursuit-evasion game: settings, immutable state, pure reset/step, whole-game play."""

from lfg.game.config import GameConfig
from lfg.game.core import (
    ACTION_NAMES,
    DOWN,
    LEFT,
    N_ACTIONS,
    RIGHT,
    STAY,
    UP,
    make_state,
    reset,
    reset_batch,
    step,
)
from lfg.game.rollout import Trajectory, play
from lfg.game.state import GameState, batch_first, batch_last, index_game

__all__ = [
    "ACTION_NAMES",
    "DOWN",
    "LEFT",
    "N_ACTIONS",
    "RIGHT",
    "STAY",
    "UP",
    "GameConfig",
    "GameState",
    "Trajectory",
    "batch_first",
    "batch_last",
    "index_game",
    "make_state",
    "play",
    "reset",
    "reset_batch",
    "step",
]
