"""Human models by name or from a JSON file: `default`, `paper-literal`, `v1`, or your own.

A preset is a `TaskHumans` (the Sec. V humans) plus the one game rule its behaviour was
designed with, the body radius. Assigned-leader humans (data, Table I) take the preset's
field and noise. A JSON file is an object of `TaskHumans` fields, nested settings as nested
objects, and optionally `body_radius` and `make_way` (the assigned-leader humans'
setting), e.g.

    {"theta_goal": 0.7, "noise": {"kind": "boltzmann", "level": 0.3},
     "target_rule": {"kind": "social", "weight": 30}, "body_radius": 3}

Fields left out keep the `default` preset's values (`"base": "v1"` starts from another
preset). An unknown field or a bad value is an `LfgError` naming it and the allowed values.
docs/game.md describes each preset and why.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.humans.assigned import AssignedLeaderHumans
from lfg.humans.follow import FollowRule
from lfg.humans.noise import NoiseConfig
from lfg.humans.potential import FieldConfig
from lfg.humans.targets import TARGET_RULES, FixedTarget, NearestTarget, SocialTarget
from lfg.humans.task import TaskHumans

_RULE_KIND = {cls: kind for kind, cls in TARGET_RULES.items()}


@dataclass(frozen=True)
class HumanPreset:
    """A human model and the body radius it plays with.

    Attributes:
        humans: the task-mode humans (robot experiments, the browser game's simulated humans).
        body_radius: the game's `body_radius` for this model; None keeps the game's own.
        make_way: the assigned-leader humans' `make_way` (data, Table I).
        name: the preset's name, or the file it came from.
    """

    humans: TaskHumans
    body_radius: float | None = None
    make_way: float = AssignedLeaderHumans.make_way
    name: str = "custom"

    def game(self, config: GameConfig) -> GameConfig:
        """`config` with this preset's body radius."""
        if self.body_radius is None or self.body_radius == config.body_radius:
            return config
        return replace(config, body_radius=float(self.body_radius))

    def assigned(self) -> AssignedLeaderHumans:
        """Assigned-leader humans (data collection) with this preset's field and noise."""
        return AssignedLeaderHumans(
            field=self.humans.field, noise=self.humans.noise, make_way=self.make_way
        )

    def to_dict(self) -> dict[str, Any]:
        """Every setting as plain JSON values (`from_dict` of it gives this preset back)."""
        d = _dump(self.humans)
        d["body_radius"] = self.body_radius
        d["make_way"] = self.make_way
        return d


def _dump(obj: Any) -> Any:
    if is_dataclass(obj):
        d = {f.name: _dump(getattr(obj, f.name)) for f in fields(obj)}
        if type(obj) in _RULE_KIND:
            d = {"kind": _RULE_KIND[type(obj)], **d}
        return d
    if isinstance(obj, tuple):
        return list(obj)
    return obj


def _v1() -> HumanPreset:
    """The human model before bodies and "leaders lead" (kept for comparison)."""
    return HumanPreset(
        TaskHumans(
            target_rule=SocialTarget(
                weight=60.0,
                range=80.0,
                crowd=0.5,
                impatience=1.0,
                hysteresis=20.0,
                leader_weight=0.0,
            ),
            follow_rule=FollowRule(
                range=40.0, align_cos=0.3, front_cos=0.5, approach_cos=None, keep_front_cos=None
            ),
            follow_goal_share=0.0,
        ),
        body_radius=0.0,
        make_way=0.0,
        name="v1",
    )


def _paper_literal() -> HumanPreset:
    """The Appendix's field with the Sec. V weights and only what is needed to play."""
    return HumanPreset(
        TaskHumans(
            field=FieldConfig(quad_radius=None),
            target_rule=NearestTarget(hysteresis=0.0),
            follow_rule=FollowRule(enabled=False),
            patient_when_joined=False,
        ),
        body_radius=0.0,
        make_way=0.0,
        name="paper-literal",
    )


def _default() -> HumanPreset:
    return HumanPreset(TaskHumans(), body_radius=None, name="default")


def _noisy() -> HumanPreset:
    """The default humans, noisily rational: each step an action drawn with probability
    proportional to exp(cos(action, force) / 0.3); that is the field's best action 77 % of
    the time for uniformly random force directions (often the second best is close)."""
    return HumanPreset(
        TaskHumans(noise=NoiseConfig(kind="boltzmann", level=0.3)), body_radius=None, name="noisy"
    )


PRESETS = {"default": _default, "paper-literal": _paper_literal, "v1": _v1, "noisy": _noisy}


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp: Any, path: str) -> Any:
    """`value` checked against the annotation `tp` (numbers, bools, literals, options)."""
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        allowed = typing.get_args(tp)
        if value not in allowed:
            raise LfgError(path, f"must be one of {list(allowed)}, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(value, a, path)
            except LfgError as e:
                errors.append(str(e))
        raise LfgError(path, f"must be {' or '.join(_type_name(a) for a in args)}, got {value!r}")
    if tp is bool:
        if not isinstance(value, bool):
            raise LfgError(path, f"must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise LfgError(path, f"must be an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise LfgError(path, f"must be a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise LfgError(path, f"must be a string, got {value!r}")
        return value
    raise LfgError(path, f"cannot be set from a file (type {_type_name(tp)})")


def _build(cls: type, base: Any, d: Any, path: str) -> Any:
    """A `cls` from `base` with the fields in `d` overridden (nested objects recursively)."""
    if not isinstance(d, dict):
        raise LfgError(path, f"must be a JSON object of {cls.__name__} fields, got {d!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(d) - set(names))
    if unknown:
        raise LfgError(f"{path}.{unknown[0]}", f"unknown field; allowed {names}")
    kw = {}
    for name, value in d.items():
        sub = f"{path}.{name}"
        current = getattr(base, name)
        if name == "target_rule":
            kw[name] = _target_rule(current, value, sub)
        elif is_dataclass(current):
            kw[name] = _build(type(current), current, value, sub)
        else:
            kw[name] = _convert(value, hints[name], sub)
    try:
        return replace(base, **kw)
    except LfgError as e:
        # Settings name their own fields ("range", or "follow_rule.range"): prefix the path.
        own = e.field.removeprefix(path.rsplit(".", 1)[-1] + ".")
        raise LfgError(f"{path}.{own}", str(e).split(": ", 1)[-1]) from None
    except TypeError as e:
        raise LfgError(path, str(e)) from None


def _target_rule(current: Any, value: Any, path: str) -> Any:
    if not isinstance(value, dict):
        raise LfgError(path, f"must be a JSON object with a 'kind', got {value!r}")
    kind = value.get("kind", _RULE_KIND[type(current)])
    if kind not in TARGET_RULES:
        raise LfgError(f"{path}.kind", f"must be one of {sorted(TARGET_RULES)}, got {kind!r}")
    cls = TARGET_RULES[kind]
    base = current if isinstance(current, cls) else cls()
    rest = {k: v for k, v in value.items() if k != "kind"}
    return _build(cls, base, rest, path)


def from_dict(d: dict[str, Any], name: str = "custom") -> HumanPreset:
    """A preset from a JSON object (see the module docstring)."""
    if not isinstance(d, dict):
        raise LfgError("humans", f"must be a JSON object of human-model fields, got {d!r}")
    d = dict(d)
    base_name = d.pop("base", "default")
    if base_name not in PRESETS:
        raise LfgError("humans.base", f"must be one of {sorted(PRESETS)}, got {base_name!r}")
    base = PRESETS[base_name]()
    body = d.pop("body_radius", base.body_radius)
    if body is not None:
        body = _convert(body, float, "humans.body_radius")
        if not 0 <= body < 50:
            raise LfgError("humans.body_radius", f"must be in [0, 50), got {body!r}")
    behind = _convert(d.pop("make_way", base.make_way), float, "humans.make_way")
    if behind < 0:
        raise LfgError("humans.make_way", f"must be >= 0, got {behind!r}")
    humans = _build(TaskHumans, base.humans, d, "humans")
    return HumanPreset(humans, body_radius=body, make_way=behind, name=name)


def load_humans(spec: str | Path | HumanPreset | None) -> HumanPreset:
    """The preset called `spec`, or the one in the JSON file `spec` (None: `default`)."""
    if isinstance(spec, HumanPreset):
        return spec
    if spec is None:
        return PRESETS["default"]()
    s = str(spec)
    if s in PRESETS:
        return PRESETS[s]()
    path = Path(s)
    if path.suffix != ".json":
        raise LfgError("humans", f"must be a preset {sorted(PRESETS)} or a .json file, got {s!r}")
    if not path.is_file():
        raise LfgError("humans", f"{path} not found")
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise LfgError("humans", f"cannot read {path}: {e}") from None
    return from_dict(d, name=path.name)


def edge_humans(preset: HumanPreset) -> TaskHumans:
    """The edge task's human (paper Sec. V-A): the preset's human with a fixed goal."""
    return dataclasses.replace(preset.humans, target_rule=FixedTarget())


__all__ = ["PRESETS", "HumanPreset", "edge_humans", "from_dict", "load_humans"]
