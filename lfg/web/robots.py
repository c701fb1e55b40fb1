"""Name -> object registries of robot policies and simulated-human models for mixed teams.

A study names its robot and simulated humans; the server builds them here. Later planners
(the LFG policies) register themselves with `register_robot` under the same interface
(`lfg.planning.policy.RobotPolicy`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lfg.errors import LfgError
from lfg.humans.presets import HumanPreset, load_humans
from lfg.planning.baselines import ToFarthestGoal, ToGoalFarthestPlayer, ToOnePlayer, ToTargetGoal
from lfg.planning.policy import RandomRobot, RobotPolicy, StayRobot

# The paper's baselines (Sec. V-B, V-C); the LFG planners need a model and are registered
# with `register_robot` by whoever loads it.
_ROBOTS: dict[str, Callable[[], RobotPolicy]] = {
    "random": RandomRobot,
    "stay": StayRobot,
    "to_one_player": ToOnePlayer,
    "to_farthest_goal": ToFarthestGoal,
    "to_target_goal": ToTargetGoal,
    "to_goal_farthest_player": ToGoalFarthestPlayer,
}
# "assigned": moves toward its assigned leader (paper Sec. III-A); "task": the Sec. V model.
# Each is built from a human-model preset (`lfg.humans.presets`).
_SIM_HUMANS: dict[str, Callable[[HumanPreset], Any]] = {
    "assigned": HumanPreset.assigned,
    "task": lambda preset: preset.humans,
}


def register_robot(name: str, factory: Callable[[], RobotPolicy]) -> None:
    """Offer a robot policy under `name` (its factory takes no arguments)."""
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise LfgError("robot", f"names use letters, digits, _ and -, got {name!r}")
    _ROBOTS[name] = factory


def robot_names() -> list[str]:
    return sorted(_ROBOTS)


def sim_model_names() -> list[str]:
    return sorted(_SIM_HUMANS)


def make_robot(name: str) -> RobotPolicy:
    """The robot policy registered as `name`."""
    if name not in _ROBOTS:
        raise LfgError("robot", f"unknown robot policy {name!r}; allowed {robot_names()}")
    return _ROBOTS[name]()


def make_sim_humans(name: str, humans: str | HumanPreset | None = None) -> Any:
    """The simulated-human model registered as `name` (a `lfg.humans.HumanModel`), built
    from the preset or JSON file `humans` (default: the `default` preset)."""
    if name not in _SIM_HUMANS:
        raise LfgError("sim_model", f"unknown model {name!r}; allowed {sim_model_names()}")
    return _SIM_HUMANS[name](load_humans(humans))
