"""Robot policies by name: the one registry the experiments, the CLI and the browser use."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from lfg.errors import LfgError
from lfg.planning.baselines import ToFarthestGoal, ToGoalFarthestPlayer, ToOnePlayer, ToTargetGoal
from lfg.planning.lead_robot import LeadRobot
from lfg.planning.policy import RandomRobot, StayRobot
from lfg.planning.task import TASK_KINDS
from lfg.planning.wander import WanderRobot


@dataclass(frozen=True)
class PolicySpec:
    """A named robot policy.

    Attributes:
        name: what the experiments, the CLI and the browser call it.
        build: `build(task_kind, model, **settings) -> RobotPolicy`.
        needs_model: it needs a leadership model (an LFG policy).
        tasks: the task kinds it is meant for (`lfg.planning.task.TASK_KINDS`).
        summary: one line for help texts.
        switchable: a settings-only policy without arrays, so several can share one
            compiled game behind `lfg.planning.switch.SwitchRobot`.
    """

    name: str
    build: Callable[..., Any]
    needs_model: bool = False
    tasks: tuple[str, ...] = TASK_KINDS
    summary: str = ""
    switchable: bool = False


def _simple(cls: type) -> Callable[..., Any]:
    def build(task_kind: str, model: Any = None, **settings: Any) -> Any:
        return cls(**settings)

    return build


def _lfg(target: str) -> Callable[..., Any]:
    def build(task_kind: str, model: Any = None, **planner: Any) -> Any:
        from lfg.planning.lfg_policy import lfg_pursuer

        return lfg_pursuer(model, target, task_kind, **planner)

    return build


def _plan(target: str) -> Callable[..., Any]:
    def build(task_kind: str, model: Any = None, **planner: Any) -> Any:
        from lfg.planning.plan_policy import plan_pursuer

        return plan_pursuer(model, target, task_kind, **planner)

    return build


_TASKS = ("adversarial", "cooperative")
_REGISTRY: dict[str, PolicySpec] = {}


def register_policy(spec: PolicySpec, replace: bool = False) -> None:
    """Offer a robot policy under `spec.name` everywhere (experiments, CLI, browser)."""
    if not spec.name or not spec.name.replace("_", "").replace("-", "").isalnum():
        raise LfgError("policy", f"names use letters, digits, _ and -, got {spec.name!r}")
    if spec.name in _REGISTRY and not replace:
        raise LfgError("policy", f"{spec.name!r} is already registered (pass replace=True)")
    bad = set(spec.tasks) - set(TASK_KINDS)
    if bad:
        raise LfgError("tasks", f"unknown task kinds {sorted(bad)}; allowed {list(TASK_KINDS)}")
    _REGISTRY[spec.name] = spec


for _spec in (
    PolicySpec(
        "LFG_closest_pursuer", _lfg("closest"), True, _TASKS, "Eq. 2, the human nearest the robot"
    ),
    PolicySpec(
        "LFG_influential_pursuer", _lfg("influential"), True, _TASKS, "Eq. 2, i* of the graph"
    ),
    PolicySpec("LFG_edge", _lfg("task"), True, ("edge",), "Eq. 2/3, the task's given human"),
    PolicySpec(
        "LFG_plan_closest",
        _plan("closest"),
        True,
        _TASKS,
        "sequence search, humans respond to the robot; the human nearest the robot",
    ),
    PolicySpec(
        "LFG_plan_influential",
        _plan("influential"),
        True,
        _TASKS,
        "sequence search, humans respond to the robot; i* of the graph",
    ),
    PolicySpec(
        "LFG_plan_edge",
        _plan("task"),
        True,
        ("edge",),
        "sequence search, humans respond to the robot; the task's given human",
    ),
    PolicySpec(
        "lead_from_ahead",
        _simple(LeadRobot),
        tasks=("edge", "adversarial", "cooperative"),
        summary="no model: walks close ahead of a human (the task's, else the nearest), "
        "turning it off its goal (cooperative: towards g*)",
    ),
    PolicySpec(
        "random", _simple(RandomRobot), summary="a random action each step", switchable=True
    ),
    PolicySpec("stay", _simple(StayRobot), summary="never moves", switchable=True),
    PolicySpec(
        "wander", _simple(WanderRobot), summary="walks to a new random waypoint every 40 steps"
    ),
    PolicySpec(
        "to_one_pursuer",
        _simple(ToOnePlayer),
        tasks=("adversarial", "free"),
        summary="chases one human chosen at the start",
        switchable=True,
    ),
    PolicySpec(
        "to_farthest_goal",
        _simple(ToFarthestGoal),
        tasks=("adversarial", "free"),
        summary="goes to the goal farthest from the humans",
        switchable=True,
    ),
    PolicySpec(
        "to_target_goal",
        _simple(ToTargetGoal),
        tasks=("cooperative",),
        summary="goes straight to g* and stays",
        switchable=True,
    ),
    PolicySpec(
        "to_goal_farthest_player",
        _simple(ToGoalFarthestPlayer),
        tasks=("cooperative",),
        summary="goes to the human farthest from g*",
        switchable=True,
    ),
):
    register_policy(_spec)

# The built-in names (the registry may grow: use `policy_names()` for the current list).
MODEL_POLICIES = tuple(n for n, s in _REGISTRY.items() if s.needs_model)
SIMPLE_POLICIES = {n: s for n, s in _REGISTRY.items() if s.switchable}
POLICY_NAMES = tuple(_REGISTRY)


def policy_names(task_kind: str | None = None) -> list[str]:
    """Registered policy names (those meant for `task_kind`, if given), in registry order."""
    return [n for n, s in _REGISTRY.items() if task_kind is None or task_kind in s.tasks]


def policy_spec(name: str) -> PolicySpec:
    """The registry entry of `name`."""
    if name not in _REGISTRY:
        raise LfgError("policy", f"unknown policy {name!r}; allowed {policy_names()}")
    return _REGISTRY[name]


def make_policy(name: str, task_kind: str, model: Any = None, **settings: Any) -> Any:
    """The robot policy called `name` for a task of kind `task_kind`.

    LFG policies need `model` (a `LeadershipModel` or its params); `settings` (e.g.
    horizon=20) go to `lfg.planning.lfg_policy.LFGPolicy` (`LFG_plan_*`:
    `lfg.planning.plan_policy.PlanPolicy`). Simple policies take none.
    """
    spec = policy_spec(name)
    if spec.needs_model and model is None:
        raise LfgError("model", f"policy {name!r} needs a leadership model")
    if spec.switchable and settings:
        raise LfgError("planner", f"policy {name!r} takes no settings, got {sorted(settings)}")
    return spec.build(task_kind, model, **settings)
