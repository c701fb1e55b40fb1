"""When a task-mode human follows another agent instead of heading for a goal (ours).

A human starts following agent j (a human or the robot) when j walks close ahead of it in
about the same direction: within `range`, in front (cos(heading_i, q_j - q_i) > front_cos),
moving (|heading_j| > min_speed), aligned (cos(heading_j, heading_i) > align_cos) and not
approaching it (cos(heading_j, q_j - q_i) >= approach_cos: a leader walks on, it does not
come at its follower). It keeps following while j stays within `lose_range`, keeps moving,
stays ahead (cos(heading_i, q_j - q_i) > keep_front_cos) and does not turn back on it, for
at most `patience` steps, then ignores everyone for `cooldown` steps. Chains are allowed,
cycles are not (a human never follows an agent whose chain of leaders leads back to it).
The nearest eligible agent wins. This is how following can change where a person goes,
and what a robot that "leads" exploits; docs/game.md explains the choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError, check_int
from lfg.game.config import GameConfig
from lfg.game.params import settings_pytree
from lfg.game.state import GameState

NONE = -1


@settings_pytree
@dataclass(frozen=True)
class FollowRule:
    """Settings of the follow rule (distances in units, speeds in units per step).

    `approach_cos` and `keep_front_cos` are the "leaders lead" conditions; None turns each
    off (the v1 rule, under which a robot chasing a human could become its leader).
    `range` (2.0 m) and `align_cos` are fitted to real pedestrians walking together
    (`lfg fit humans`, docs/humans-fit.md); the others are chosen.
    """

    enabled: bool = True
    range: float = 23.1
    lose_range: float = 80.0
    front_cos: float = 0.5
    align_cos: float = 0.15
    min_speed: float = 0.3
    patience: int = 300
    cooldown: int = 50
    approach_cos: float | None = 0.0
    keep_front_cos: float | None = 0.0

    def __post_init__(self) -> None:
        for name in ("range", "lose_range", "min_speed"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v >= 0):
                raise LfgError(f"follow_rule.{name}", f"must be a number >= 0, got {v!r}")
        for name in ("front_cos", "align_cos", "approach_cos", "keep_front_cos"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, int | float) and -1.0 <= v <= 1.0):
                raise LfgError(f"follow_rule.{name}", f"must be a cosine in [-1, 1], got {v!r}")
        for name in ("patience", "cooldown"):
            object.__setattr__(self, name, check_int(getattr(self, name), f"follow_rule.{name}", 0))


class FollowState(eqx.Module):
    """leader: (H, *B) int32 agent followed, or -1; clock: (H, *B) int32 steps following
    (>= 0), or a negative count of cooldown steps left."""

    leader: jax.Array
    clock: jax.Array


def init_follow(config: GameConfig, batch_shape: tuple[int, ...]) -> FollowState:
    shape = (config.n_humans,) + batch_shape
    return FollowState(jnp.full(shape, NONE, jnp.int32), jnp.zeros(shape, jnp.int32))


def _on_chain(leader: jax.Array, n_humans: int) -> jax.Array:
    """(H, H, *B) bool: human i is on human j's chain of leaders (entry [j, i])."""
    rows = []
    for j in range(n_humans):
        cur = leader[j]
        hit = [jnp.zeros_like(cur, bool) for _ in range(n_humans)]
        for _ in range(n_humans):
            for i in range(n_humans):
                hit[i] = hit[i] | (cur == i)
            nxt = jnp.full_like(cur, NONE)
            for k in range(n_humans):
                nxt = jnp.where(cur == k, leader[k], nxt)
            cur = nxt
        rows.append(jnp.stack(hit))
    return jnp.stack(rows)


def update_follow(
    rule: FollowRule, fs: FollowState, heading: jax.Array, state: GameState, config: GameConfig
) -> FollowState:
    """One step of the follow rule. heading: (A, 2, *B) smoothed agent velocities."""
    if not rule.enabled:
        return fs
    h, a = config.n_humans, config.n_agents
    pos = state.agent_pos
    rel = pos[None] - pos[:h, None]  # (H, A, 2, *B): from i to j
    dist = jnp.sqrt(rel[:, :, 0] ** 2 + rel[:, :, 1] ** 2)
    speed = jnp.sqrt(heading[:, 0] ** 2 + heading[:, 1] ** 2)  # (A, *B)
    hi = heading[:h, None]  # (H, 1, 2, *B)
    cos_front = (hi * rel).sum(axis=2) / jnp.maximum(speed[:h, None] * dist, 1e-9)
    cos_align = (hi * heading[None]).sum(axis=2) / jnp.maximum(speed[:h, None] * speed[None], 1e-9)
    # cos(heading_j, q_j - q_i) < 0: j comes towards i.
    cos_away = (heading[None] * rel).sum(axis=2) / jnp.maximum(speed[None] * dist, 1e-9)
    recedes = (
        jnp.ones_like(dist, bool) if rule.approach_cos is None else cos_away >= rule.approach_cos
    )
    ahead = (
        jnp.ones_like(dist, bool)
        if rule.keep_front_cos is None
        else cos_front > rule.keep_front_cos
    )
    moving = speed > rule.min_speed
    not_self = ~jnp.eye(h, a, dtype=bool).reshape((h, a) + (1,) * state.t.ndim)
    # A human may not follow an agent whose chain leads back to it (no cycles).
    chain = _on_chain(fs.leader, h)  # [j, i]: i on j's chain
    cyc = jnp.concatenate(
        [jnp.swapaxes(chain, 0, 1), jnp.zeros((h, a - h) + chain.shape[2:], bool)], axis=1
    )
    eligible = (
        not_self
        & ~cyc
        & (dist < rule.range)
        & (cos_front > rule.front_cos)
        & (cos_align > rule.align_cos)
        & recedes
        & moving[None]
        & moving[:h, None]
    )
    nearest = jnp.argmin(jnp.where(eligible, dist, jnp.inf), axis=1).astype(jnp.int32)
    start = eligible.any(axis=1) & (fs.clock >= 0) & (fs.leader == NONE)
    cur = jnp.clip(fs.leader, 0, a - 1)

    def of_leader(x: jax.Array) -> jax.Array:
        return jnp.take_along_axis(x, cur[:, None], axis=1)[:, 0]

    keep = (
        (fs.leader != NONE)
        & (of_leader(dist) < rule.lose_range)
        & of_leader(jnp.broadcast_to(moving, (h,) + moving.shape))
        & of_leader(recedes)
        & of_leader(ahead)
        & (fs.clock < rule.patience)
    )
    stop = (fs.leader != NONE) & ~keep
    leader = jnp.where(keep, fs.leader, jnp.where(start, nearest, NONE))
    clock = jnp.where(
        keep,
        fs.clock + 1,
        jnp.where(start, 0, jnp.where(stop, -rule.cooldown, jnp.minimum(fs.clock + 1, 0))),
    )
    return FollowState(leader.astype(jnp.int32), clock.astype(jnp.int32))
