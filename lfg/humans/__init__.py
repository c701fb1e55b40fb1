"""Simulated humans: the potential-field planner (Eq. 1) and the strategies built on it."""

from lfg.humans.assigned import AssignedLeaderHumans, AssignedState
from lfg.humans.base import HumanModel
from lfg.humans.leaders import (
    balanced_leaders,
    check_leaders,
    enumerate_leader_configs,
    is_acyclic,
    sample_leaders,
)
from lfg.humans.noise import NoiseConfig
from lfg.humans.potential import FieldConfig, force, greedy_action, potential
from lfg.humans.targets import FixedTarget, NearestTarget, SocialTarget, TargetRule
from lfg.humans.task import TaskHumans, TaskState

__all__ = [
    "AssignedLeaderHumans",
    "AssignedState",
    "FieldConfig",
    "FixedTarget",
    "HumanModel",
    "NearestTarget",
    "NoiseConfig",
    "SocialTarget",
    "TargetRule",
    "TaskHumans",
    "TaskState",
    "balanced_leaders",
    "check_leaders",
    "enumerate_leader_configs",
    "force",
    "greedy_action",
    "is_acyclic",
    "potential",
    "sample_leaders",
]
