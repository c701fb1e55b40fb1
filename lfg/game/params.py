"""Settings as pytrees: their numbers are parameters, the rest is structure (issue 24).

A settings dataclass registered with `settings_pytree` flattens into

- parameters: the fields declared `float` (or `float | None` when set), and nested
  registered settings: weights, radii, ranges, thresholds, temperatures;
- structure: every other field (counts, switches, rule kinds, a `None` that turns a
  rule off, and a 0 in a field declared a switch, such as the game's body radius), kept
  in the tree's static part.

As plain Python floats the parameters are still constants to `eqx.filter_jit` (each value
compiles its own program, as before). `traced(settings)` turns them into float32 arrays,
so one compiled program serves every value of a structure, and a batch of settings
(`stack_settings`) can be `vmap`ped. A traced value rounds differently from a
compiled-in constant (docs/reproduction.md), so the two forms agree statistically, not
bit for bit. Like gymnax's `EnvParams`, the parameters are passed, not closed over.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, TypeVar

import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError

T = TypeVar("T")

_REGISTERED: set[type] = set()


def _is_param_field(f: dataclasses.Field) -> bool:
    t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    return t.replace(" ", "") in ("float", "float|None")


def is_settings(obj: Any) -> bool:
    """Whether `obj` is an instance of a class registered with `settings_pytree`."""
    return type(obj) in _REGISTERED


def settings_pytree(
    cls: type[T] | None = None,
    *,
    params: tuple[str, ...] | None = None,
    switches: tuple[str, ...] = (),
):
    """Register a frozen settings dataclass as a pytree (parameters as leaves, see above).

    params: the parameter fields, when they are not exactly the ones declared `float`
    (e.g. a seed or a period that may vary without a new program; such a field must be
    read as an array, since `traced` makes it float32).
    switches: parameter fields whose 0 turns their rule off: a 0 is structure (its code
    is not compiled in, `is_zero` says so), any other value a parameter.
    Use as `@settings_pytree` or `@settings_pytree(params=(...), switches=(...))`.

    Unflattening does not run `__post_init__`: a traced value cannot be checked in
    Python, and the settings were checked when they were made.
    """
    if cls is None:
        return lambda c: _register(c, params, switches)
    return _register(cls, params, switches)


def _register(
    cls: type[T], params: tuple[str, ...] | None, switches: tuple[str, ...] = ()
) -> type[T]:
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    if params is None:
        param_names = tuple(f.name for f in fields if _is_param_field(f))
    else:
        unknown = set(params) - {f.name for f in fields}
        if unknown:
            raise LfgError("params", f"{sorted(unknown)} are not fields of {cls.__name__}")
        param_names = tuple(f.name for f in fields if f.name in params)
    other_names = tuple(f.name for f in fields if f.name not in param_names)
    if set(switches) - set(param_names):
        raise LfgError("switches", f"{sorted(set(switches) - set(param_names))} are not parameters")

    def flatten(obj: Any) -> tuple[list[Any], tuple[Any, ...]]:
        # A None parameter (its rule off) is an empty subtree: structure, not a leaf; so
        # is a switch at a known 0.
        kids, names, statics = [], [], []
        for n in param_names:
            v = getattr(obj, n)
            if n in switches and is_zero(v):
                statics.append((n, v))
            else:
                kids.append(v)
                names.append(n)
        for n in other_names:
            v = getattr(obj, n)
            if is_settings(v):
                kids.append(v)
                names.append(n)
            else:
                statics.append((n, v))
        return kids, (tuple(names), tuple(statics))

    def unflatten(aux: tuple[Any, ...], kids: Sequence[Any]) -> Any:
        names, statics = aux
        obj = object.__new__(cls)
        for n, v in (*zip(names, kids, strict=True), *statics):
            object.__setattr__(obj, n, v)
        return obj

    jax.tree_util.register_pytree_node(cls, flatten, unflatten)
    _REGISTERED.add(cls)
    return cls


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float | np.floating | np.integer) and not isinstance(x, bool)


def is_zero(x: Any) -> bool:
    """Whether a parameter is a known 0 (a Python number); a traced one never is."""
    return _is_number(x) and x == 0


def traced(settings: T) -> T:
    """`settings` with every parameter a float32 array: one compile per structure.

    Anything that is not registered settings (another human model, a learned policy's
    module, None) comes back as is.
    """
    if not is_settings(settings):
        return settings
    return jax.tree.map(lambda x: jnp.asarray(x, jnp.float32) if _is_number(x) else x, settings)


def structure(settings: Any) -> Any:
    """What one compiled program is specific to: the settings' tree without the values."""
    return jax.tree.structure(settings)


def stack_settings(settings: Sequence[T]) -> T:
    """One settings object whose parameters have a leading axis (len(settings),), for
    `jax.vmap` over settings of one structure (e.g. the points of a sweep)."""
    if not settings:
        raise LfgError("settings", "need at least one settings object to stack")
    first = structure(settings[0])
    for i, s in enumerate(settings[1:], 1):
        if structure(s) != first:
            raise LfgError(
                "settings",
                f"settings {i} has another structure than settings 0 (a count, switch, rule "
                "kind or None differs); only parameters may vary in a stack",
            )
    return jax.tree.map(lambda *xs: jnp.asarray(np.asarray(xs, np.float32)), *settings)


__all__ = ["is_settings", "is_zero", "settings_pytree", "stack_settings", "structure", "traced"]
