"""Robot policies by name, for the experiments, the CLI and the browser game."""

from __future__ import annotations

from typing import Any

from lfg.errors import LfgError
from lfg.planning.baselines import ToFarthestGoal, ToGoalFarthestPlayer, ToOnePlayer, ToTargetGoal
from lfg.planning.policy import RandomRobot, StayRobot

MODEL_POLICIES = ("LFG_closest_pursuer", "LFG_influential_pursuer", "LFG_edge")
SIMPLE_POLICIES = {
    "random": RandomRobot,
    "stay": StayRobot,
    "to_one_pursuer": ToOnePlayer,
    "to_farthest_goal": ToFarthestGoal,
    "to_target_goal": ToTargetGoal,
    "to_goal_farthest_player": ToGoalFarthestPlayer,
}
POLICY_NAMES = (*MODEL_POLICIES, *SIMPLE_POLICIES)


def make_policy(name: str, task_kind: str, model: Any = None, **planner: Any) -> Any:
    """The robot policy called `name` for a task of kind `task_kind`.

    LFG policies need `model` (a `LeadershipModel` or its params); `planner` settings
    (e.g. horizon=20) go to `lfg.planning.lfg_policy.LFGPolicy`.
    """
    if name in SIMPLE_POLICIES:
        return SIMPLE_POLICIES[name]()
    if name not in MODEL_POLICIES:
        raise LfgError("policy", f"unknown policy {name!r}; allowed {list(POLICY_NAMES)}")
    if model is None:
        raise LfgError("model", f"policy {name!r} needs a leadership model")
    from lfg.planning.lfg_policy import lfg_pursuer

    target = {
        "LFG_closest_pursuer": "closest",
        "LFG_influential_pursuer": "influential",
        "LFG_edge": "task",
    }[name]
    return lfg_pursuer(model, target, task_kind, **planner)
