"""The five actions of every agent (paper Sec. II): codes, names and unit displacements."""

from __future__ import annotations

import numpy as np

STAY, UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3, 4
N_ACTIONS = 5
ACTION_NAMES = ("stay", "up", "down", "left", "right")
# Unit displacement of each action; y points up (the renderer flips it for the screen).
ACTION_DX = np.array([0.0, 0.0, 0.0, -1.0, 1.0], np.float32)
ACTION_DY = np.array([0.0, 1.0, -1.0, 0.0, 0.0], np.float32)
