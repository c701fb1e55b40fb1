"""The pursuit-evasion game: settings, immutable state, pure reset/step, the team step, play;
settings as traced parameters."""

from lfg.game.actions import (
    ACTION_NAMES,
    DOWN,
    LEFT,
    N_ACTIONS,
    RIGHT,
    STAY,
    UP,
    Action,
)
from lfg.game.config import GameConfig
from lfg.game.core import make_state, reset, reset_batch, step
from lfg.game.params import settings_pytree, stack_settings, traced
from lfg.game.rollout import Trajectory, play, play_sweep
from lfg.game.state import GameState, batch_first, batch_last, index_game
from lfg.game.task import TASK_KINDS, TaskSpec, draw_games, draw_task, free_task
from lfg.game.team import TeamStep, team_step

__all__ = [
    "ACTION_NAMES",
    "DOWN",
    "LEFT",
    "N_ACTIONS",
    "RIGHT",
    "STAY",
    "TASK_KINDS",
    "UP",
    "Action",
    "GameConfig",
    "GameState",
    "TaskSpec",
    "TeamStep",
    "Trajectory",
    "batch_first",
    "batch_last",
    "draw_games",
    "draw_task",
    "free_task",
    "index_game",
    "make_state",
    "play",
    "play_sweep",
    "reset",
    "reset_batch",
    "settings_pytree",
    "stack_settings",
    "step",
    "team_step",
    "traced",
]
