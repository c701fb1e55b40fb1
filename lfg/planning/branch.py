"""Several robot policies in one compiled game, only the chosen one computed."""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.game.config import GameConfig
from lfg.game.lanes import lane_period
from lfg.game.state import GameState
from lfg.planning.task import TaskSpec


class BranchRobot(eqx.Module):
    """Acts as `policies[choice]`, through `jax.lax.switch`: only that policy computes.

    For policies too costly to run side by side (`SwitchRobot` runs every policy each
    step): the planners. Playing each in turn (a new `choice`, or another policy of the
    same compiled structure in its slot) compiles the game and the humans once, where
    one game per policy compiled them once each. Every policy keeps its memory and sees
    exactly the keys it would see alone, so the results are its own.

    Attributes:
        policies: the policies (modules with traced arrays, or settings objects).
        choice: () int32 index of the policy that acts.
    """

    policies: tuple[Any, ...]
    choice: jax.Array = eqx.field(converter=lambda v: jnp.asarray(v, jnp.int32), default=0)

    @property
    def lane_period(self) -> int | None:
        """`lfg.game.lanes`: the policies' common period (None if one cannot)."""
        return lane_period(*self.policies)

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec):
        return tuple(p.init(key, state, config, task) for p in self.policies)

    def act(self, key, rstate, state: GameState, config: GameConfig):
        def branch(i: int):
            def run(rs):
                action, mine = self.policies[i].act(key, rs[i], state, config)
                return action.astype(jnp.int32), rs[:i] + (mine,) + rs[i + 1 :]

            return run

        return jax.lax.switch(self.choice, [branch(i) for i in range(len(self.policies))], rstate)


def same_structure(a: Any, b: Any) -> bool:
    """Whether policies `a` and `b` compile to the same program: the same settings and
    array shapes, whatever the arrays hold (e.g. the LFG rows' traced target rules)."""

    def signature(p: Any) -> tuple:
        arrays, settings = eqx.partition(p, eqx.is_array)
        shapes = [(x.shape, x.dtype) for x in jax.tree.leaves(arrays)]
        return (
            jax.tree.structure(arrays),
            shapes,
            jax.tree.structure(settings),
            jax.tree.leaves(settings),
        )

    return signature(a) == signature(b)


def branch_robots(policies: list[Any]) -> list[Any]:
    """One `BranchRobot` per policy, all of one compiled structure: a slot per distinct
    structure (`same_structure`), holding that policy where it is the chosen one. Policies
    of one structure already share a compilation: they are returned as they are."""
    slots: list[Any] = []
    slot_of = []
    for p in policies:
        for j, q in enumerate(slots):
            if same_structure(p, q):
                slot_of.append(j)
                break
        else:
            slot_of.append(len(slots))
            slots.append(p)
    if len(slots) < 2:
        return list(policies)
    out = []
    for p, j in zip(policies, slot_of, strict=True):
        mine = tuple(p if k == j else q for k, q in enumerate(slots))
        out.append(BranchRobot(mine, j))
    return out
