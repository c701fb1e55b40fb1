"""When a task-mode human follows another agent instead of heading for a goal (ours).

A human starts following agent j (a human or the robot) when j walks close ahead of it in
about the same direction: within `range`, in front (cos(heading_i, q_j - q_i) > front_cos),
moving (|heading_j| > min_speed) and aligned (cos(heading_j, heading_i) > align_cos). It
keeps following while j stays within `lose_range` and keeps moving, for at most `patience`
steps, then ignores everyone for `cooldown` steps. Chains are allowed, cycles are not (a
human never follows an agent whose chain of leaders leads back to it). Nearest eligible
agent wins. This is how following can change where a person goes, and what a robot that
"leads" exploits; docs/game.md explains the choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.game.config import GameConfig
from lfg.game.state import GameState

NONE = -1


@dataclass(frozen=True)
class FollowRule:
    """Settings of the follow rule (distances in units, speeds in units per step)."""

    enabled: bool = True
    range: float = 40.0
    lose_range: float = 80.0
    front_cos: float = 0.5
    align_cos: float = 0.3
    min_speed: float = 0.3
    patience: int = 300
    cooldown: int = 50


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
        & moving[None]
        & moving[:h, None]
    )
    nearest = jnp.argmin(jnp.where(eligible, dist, jnp.inf), axis=1).astype(jnp.int32)
    start = eligible.any(axis=1) & (fs.clock >= 0) & (fs.leader == NONE)
    cur = jnp.clip(fs.leader, 0, a - 1)
    d_cur = jnp.take_along_axis(dist, cur[:, None], axis=1)[:, 0]
    keep = (
        (fs.leader != NONE)
        & (d_cur < rule.lose_range)
        & (
            jnp.take_along_axis(
                jnp.broadcast_to(moving, (h,) + moving.shape), cur[:, None], axis=1
            )[:, 0]
        )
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
