"""Published models of collective motion with known leaders (docs/movement-models.md).

Each model is one file with one frozen settings dataclass whose `simulate(key, n_games)`
returns a `Dataset` with a ground-truth leader for every agent and step. A new model is a
new file and one line in `MOVEMENT_MODELS`.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from lfg.data.movement.base import IntRange, MovementModel, Uniform
from lfg.errors import LfgError

__all__ = ["MOVEMENT_MODELS", "IntRange", "MovementModel", "Uniform", "movement_model"]

# name -> "module:class"; modules load (and import JAX) only when a model is asked for.
MOVEMENT_MODELS: dict[str, str] = {
    "assigned": "lfg.data.movement.assigned:AssignedLeaderGames",
    "couzin": "lfg.data.movement.couzin:CouzinModel",
    "delayed_following": "lfg.data.movement.delayed_following:DelayedFollowingModel",
    "social_force": "lfg.data.movement.social_force:SocialForceModel",
}


def movement_model(name: str, **settings: Any) -> MovementModel:
    """The movement model `name` with its default settings, overridden by `settings`.

    Raises:
        LfgError("movement", ...) for an unknown name; the model's own `LfgError` for a
        bad setting (a field it does not have: `LfgError("settings", ...)`).
    """
    if name not in MOVEMENT_MODELS:
        raise LfgError("movement", f"unknown model {name!r}; allowed: {', '.join(MOVEMENT_MODELS)}")
    module, cls = MOVEMENT_MODELS[name].split(":")
    model = getattr(import_module(module), cls)
    try:
        return model(**settings)
    except TypeError as e:
        raise LfgError("settings", f"{name}: {e}") from None
