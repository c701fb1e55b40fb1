"""Task-mode humans (the robot experiments, paper Sec. V "Task setup").

Each human is attracted to its target goal (theta_goal = 0.6) and to the crowd centre
(theta_crowd = 0.4) and repelled (theta_repel = 1) by every other agent and every live
non-target goal. Its target goal follows a `TargetRule`; the target is its ground-truth
leader.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.bodies import blocked_moves, has_bodies
from lfg.game.config import GameConfig
from lfg.game.core import agent_speeds
from lfg.game.params import settings_pytree
from lfg.game.state import GameState
from lfg.humans.avoid import avoid_bodies
from lfg.humans.fields import gather_cols, obstacle_weights, one_hot_cols
from lfg.humans.follow import NONE, FollowRule, FollowState, init_follow, update_follow
from lfg.humans.noise import NoiseConfig, choose_action
from lfg.humans.potential import FieldConfig, force
from lfg.humans.targets import SocialTarget, TargetRule


class TaskState(eqx.Module):
    """target: (H, *B) int32 goal index; heading: (A, 2, *B) smoothed agent velocities;
    wait: (H, M, *B) int32 steps each human has spent waiting at each goal (within
    capture range of it as its target, not following anyone), never forgotten in a game;
    follow: whom each human follows (`lfg.humans.follow`); side: (H, *B) int32 the last
    sidestep round another agent's body, 0 if none (`lfg.humans.avoid`)."""

    target: jax.Array
    heading: jax.Array
    wait: jax.Array
    follow: FollowState
    side: jax.Array


@settings_pytree
@dataclass(frozen=True)
class TaskHumans:
    """Goal-seeking, crowd-following humans.

    Attributes:
        theta_goal, theta_crowd, theta_repel: paper Sec. V weights (0.6, 0.4, 1).
        crowd_includes_robot: the crowd centre averages every other agent, the robot too
            (humans take the robot for a teammate; this is how it can pull them).
        heading_decay: weight of the newest step in the smoothed heading (an EMA).
        target_rule: how the target goal is chosen and changed.
        follow_rule: when a human follows another agent (its leader is then that agent).
        follow_goal_share: while a human follows, this share of `theta_goal` stays on its
            own target goal and the rest pulls it to its leader: it walks with its leader
            and, through its leader, towards the goal it believes its leader is heading for
            (the paper's transitivity), without forgetting its own. 0 is the v1 rule (the
            leader replaces the goal).
        patient_when_joined: a human waiting at its goal does not grow impatient while
            another human walks toward that goal (cos(heading, direction to the goal) >
            `joined_cos`). Without it, two humans waiting at different goals give up at
            the same time, swap goals, and can keep swapping until the time limit.
    """

    field: FieldConfig = dc_field(default_factory=FieldConfig)
    noise: NoiseConfig = dc_field(default_factory=NoiseConfig)
    theta_goal: float = 0.6
    theta_crowd: float = 0.4
    theta_repel: float = 1.0
    crowd_includes_robot: bool = True
    heading_decay: float = 0.1
    target_rule: TargetRule = dc_field(default_factory=SocialTarget)
    follow_rule: FollowRule = dc_field(default_factory=FollowRule)
    follow_goal_share: float = 0.5
    patient_when_joined: bool = True
    joined_cos: float = 0.7

    def __post_init__(self) -> None:
        if not 0.0 < self.heading_decay <= 1.0:
            raise LfgError("heading_decay", f"must be in (0, 1], got {self.heading_decay!r}")
        if not 0.0 <= self.follow_goal_share <= 1.0:
            raise LfgError(
                "follow_goal_share", f"must be in [0, 1], got {self.follow_goal_share!r}"
            )

    @property
    def lane_period(self) -> int | None:
        """`lfg.game.lanes`: 1 when acting draws no random numbers (no action noise; a
        random first target is drawn in `init`), else None."""
        return 1 if self.noise.kind == "none" else None

    def init(self, key: jax.Array, state: GameState, config: GameConfig) -> TaskState:
        return TaskState(
            target=self.target_rule.initial(key, state, config),
            heading=jnp.zeros_like(state.agent_pos),
            wait=jnp.zeros((config.n_humans, config.n_goals) + state.t.shape, jnp.int32),
            follow=init_follow(config, state.t.shape),
            side=jnp.zeros((config.n_humans,) + state.t.shape, jnp.int32),
        )

    def crowd_centre(self, state: GameState, config: GameConfig) -> jax.Array:
        """(H, 2, *B): mean position of the other agents (self excluded)."""
        h, a = config.n_humans, config.n_agents
        nb = state.t.ndim
        include = ~jnp.eye(h, a, dtype=bool)
        if config.has_robot and not self.crowd_includes_robot:
            include = include.at[:, config.robot_index].set(False)
        w = include.astype(jnp.float32)
        n = jnp.maximum(w.sum(axis=1), 1.0)
        w = (w / n[:, None]).reshape((h, a) + (1,) * nb)
        c = (w[:, :, None] * state.agent_pos[None]).sum(axis=1)
        # Alone in the game: the crowd is oneself (no pull).
        return jnp.where(jnp.asarray(w.sum() > 0), c, state.agent_pos[:h])

    def someone_coming(self, heading, goal_xy, state: GameState, config: GameConfig):
        """(H, *B) bool: another human walks toward human i's goal (outside its range)."""
        h, nb = config.n_humans, state.t.ndim
        to_goal = goal_xy[:, None] - state.agent_pos[None, :h]  # (i, j, 2, *B)
        dist = jnp.sqrt(to_goal[:, :, 0] ** 2 + to_goal[:, :, 1] ** 2)
        v = heading[None, :h]
        speed = jnp.sqrt(v[:, :, 0] ** 2 + v[:, :, 1] ** 2)
        cos = (to_goal * v).sum(axis=2) / jnp.maximum(dist * speed, 1e-9)
        other = ~jnp.eye(h, dtype=bool).reshape((h, h) + (1,) * nb)
        coming = other & (cos > self.joined_cos) & (dist > config.capture_radius)
        return coming.any(axis=1)

    def act(self, key, hstate: TaskState, state: GameState, config: GameConfig):
        h, a = config.n_humans, config.n_agents
        heading = (1 - self.heading_decay) * hstate.heading + self.heading_decay * state.agent_vel
        target = self.target_rule.update(
            key, hstate.target, heading, hstate.wait, state, config, hstate.follow.leader
        )
        follow = update_follow(self.follow_rule, hstate.follow, heading, state, config)
        following = follow.leader != NONE
        goal_xy = gather_cols(state.goal_pos, target)
        d = state.agent_pos[:h] - goal_xy
        arrived = (d[:, 0] ** 2 + d[:, 1] ** 2) <= config.capture_radius**2
        grow = jnp.ones_like(arrived, dtype=bool)
        if self.patient_when_joined and h > 1:
            grow = ~self.someone_coming(heading, goal_xy, state, config)
        stay = (target == hstate.target) & arrived & ~following & grow
        # Remembered per goal: a human who gave up on a goal does not return to it at once.
        at = one_hot_cols(target, config.n_goals) > 0  # (H, M, *B)
        wait = hstate.wait + (at & stay[:, None]).astype(jnp.int32)
        lead_xy = gather_cols(state.agent_pos, jnp.maximum(follow.leader, 0))
        crowd = self.crowd_centre(state, config)
        attract = jnp.stack([goal_xy, lead_xy, crowd], axis=1)  # (H, 3, 2, *B)
        share = jnp.where(following, self.follow_goal_share, 1.0)
        w_goal = self.theta_goal * share
        w_lead = self.theta_goal * (1.0 - share)
        w_crowd = jnp.full_like(share, 0.0 if a == 1 else self.theta_crowd)
        w_att = jnp.stack([w_goal, w_lead, w_crowd], axis=1).astype(jnp.float32)
        not_obs = one_hot_cols(target + a, config.n_entities) > 0
        w_rep = self.theta_repel * obstacle_weights(state, config, not_obs)
        f = force(state.agent_pos[:h], attract, w_att, state.entity_pos(), w_rep, self.field)
        k_noise = jax.random.fold_in(key, 1)
        act = choose_action(k_noise, f, self.field, self.noise)
        if has_bodies(config):
            speeds = agent_speeds(config)[:h]
            blocked = blocked_moves(state.agent_pos, speeds, config)
            leader = (one_hot_cols(follow.leader, a) > 0) & following[:, None]
            by_leader = blocked_moves(state.agent_pos, speeds, config, only=leader)
            act, side = avoid_bodies(act, f, blocked, hstate.side, by_leader)
        else:
            side = hstate.side
        return act, TaskState(target, heading, wait, follow, side)

    def leaders(self, hstate: TaskState, state: GameState, config: GameConfig):
        f = hstate.follow.leader
        return jnp.where(f != NONE, f, hstate.target + config.n_agents)
