"""Predicting how the humans respond to the robot, from the graph the robot infers.

The paper's Eq. 2 planner assumes the humans keep their velocity whatever the robot does,
so it cannot foresee that a human following the robot turns with it. Here every human
walks towards its *inferred* leader, the column of the greedy graph G* the robot holds
(`lfg.graph.OnlineGraph.leader`): an agent (whose predicted position moves, the robot's
with the robot's planned actions) or a goal. The force on human i is a simple attraction
model with the weights of the paper's Sec. V field (Eq. 1 without the repulsion, which
only matters within a few body lengths):

    F_i = theta_goal * u(goal of i - q_i)                              (leader is a goal)
    F_i = theta_goal * (share * u(goal of i - q_i)
                        + (1 - share) * u(q_leader - q_i) * gap)       (leader is an agent)
        + theta_crowd * u(centre of the others - q_i)

with u(x) = x / |x|, "goal of i" the ultimate goal of i in G* (transitivity: a follower
heads for its leader's goal), gap = clip((|q_leader - q_i| - stand_off) / stand_off, 0, 1)
(a follower stops behind its leader instead of walking into it) and the crowd including
the robot. A human moves `human_speed` along F_i.

Leader changes the graph cannot see yet are predicted by a cheap surrogate of the way
people start following someone (docs/game.md, "Following: leaders lead"): a human starts
following the robot when the robot is within `follow_range`, ahead of it, moving in about
the same direction and not coming at it, and stops when it is farther than `lose_range`.

Everything here is what a robot observes: positions, their history (the smoothed
velocities) and the leadership model's graph; never the simulator's hidden state.
Shapes: G games, A agents (humans first, the robot last), M goals, S action sequences,
k raw steps ahead.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from lfg.game.actions import ACTION_DELTA
from lfg.game.config import GameConfig
from lfg.planning.motion import pick_rows
from lfg.planning.plan_lead import LEAD, LeadMacro

_DELTA = jnp.asarray(ACTION_DELTA)  # (5, 2) unit moves of the action codes
_TINY = 1e-6


@dataclass(frozen=True)
class ResponseModel:
    """The attraction model of the prediction (defaults: the paper's Sec. V weights and
    the documented follow-onset thresholds of lfg's default humans, docs/game.md).

    Attributes:
        theta_goal, theta_crowd: attraction weights of the goal (or leader) and the crowd.
        share: the part of theta_goal a follower keeps on its own (ultimate) goal.
        stand_off: a follower slows down within 2 x this distance of its leader, stops at it.
        heading_decay: weight of the newest step in a human's predicted heading (EMA).
        onset: predict new followers of the robot (False: only the graph's leaders).
        follow_range, front_cos, align_cos: the robot is within range, ahead of the human
            (cos(heading_i, q_r - q_i) > front_cos) and aligned with it
            (cos(heading_r, heading_i) > align_cos), and not approaching it.
        lose_range: a predicted follower of the robot falls back to its goal beyond this.
    """

    theta_goal: float = 0.6
    theta_crowd: float = 0.4
    share: float = 0.5
    stand_off: float = 8.0
    heading_decay: float = 0.1
    onset: bool = True
    follow_range: float = 23.1
    front_cos: float = 0.5
    align_cos: float = 0.15
    lose_range: float = 80.0


def _unit(x: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(x / |x|, |x|) over the last axis (0 where |x| is 0)."""
    n = jnp.linalg.norm(x, axis=-1, keepdims=True)
    return x / jnp.maximum(n, _TINY), n[..., 0]


def _cos(a: jax.Array, b: jax.Array) -> jax.Array:
    return (a * b).sum(-1) / jnp.maximum(
        jnp.linalg.norm(a, axis=-1) * jnp.linalg.norm(b, axis=-1), _TINY
    )


def human_step(
    pos: jax.Array,
    leader: jax.Array,
    goal: jax.Array,
    goal_pos: jax.Array,
    alive: jax.Array,
    fallback: jax.Array,
    config: GameConfig,
    rm: ResponseModel,
) -> jax.Array:
    """(G, H, 2) every human's predicted displacement for one raw step.

    pos: (G, A, 2) positions now; leader: (G, A) int32 leader columns (agent < A <= goal
    column; -1: unknown); goal: (G, A) int32 ultimate goal (-1: none); goal_pos (G, M, 2);
    alive (G, M) bool; fallback: (G, H, 2) displacement of a human whose leader is unknown
    (its smoothed velocity).
    """
    h, a = config.n_humans, config.n_agents
    q = pos[:, :h]  # (G, H, 2)
    lead_col = leader[:, :h]
    is_agent = (lead_col >= 0) & (lead_col < a)
    is_goal = lead_col >= a
    lead_agent = jnp.take_along_axis(pos, jnp.clip(lead_col, 0, a - 1)[..., None], axis=1)
    m = goal_pos.shape[1]
    own = jnp.where(is_goal, lead_col - a, goal[:, :h])  # the goal i heads for
    has_goal = (own >= 0) & jnp.take_along_axis(alive, jnp.clip(own, 0, m - 1), axis=1)
    goal_xy = jnp.take_along_axis(goal_pos, jnp.clip(own, 0, m - 1)[..., None], axis=1)
    u_goal, _ = _unit(goal_xy - q)
    u_lead, d_lead = _unit(lead_agent - q)
    gap = jnp.clip((d_lead - rm.stand_off) / rm.stand_off, 0.0, 1.0)
    # The centre of the other agents (the robot included: humans take it for a teammate).
    centre = (pos.sum(1, keepdims=True) - q) / (a - 1)
    u_crowd, _ = _unit(centre - q)
    goal_w = jnp.where(is_agent, rm.share, 1.0) * has_goal
    force = (
        rm.theta_goal * goal_w[..., None] * u_goal
        + rm.theta_goal * ((1 - rm.share) * is_agent * gap)[..., None] * u_lead
        + rm.theta_crowd * u_crowd
    )
    direction, norm = _unit(force)
    # A follower that has caught up waits for its leader instead of drifting to the crowd.
    waiting = is_agent & (gap <= 0.0)
    step = jnp.where((norm > _TINY)[..., None] & ~waiting[..., None], direction, 0.0)
    known = (lead_col >= 0)[..., None]
    return jnp.where(known, config.human_speed * step, fallback)


def predict_responses(
    pos: jax.Array,
    vel: jax.Array,
    leader: jax.Array,
    goal: jax.Array,
    goal_pos: jax.Array,
    alive: jax.Array,
    actions: jax.Array,
    config: GameConfig,
    rm: ResponseModel = ResponseModel(),
    leading: LeadMacro | None = None,
    target: jax.Array | None = None,
    t: jax.Array | int = 0,
    toward: jax.Array | None = None,
) -> jax.Array:
    """Predicted positions of every agent for each robot action sequence.

    pos, vel: (G, A, 2) positions and smoothed velocities now; leader, goal: (G, A) int32
    the inferred leader columns and ultimate goals (`OnlineGraph.leader`, `.goal`);
    goal_pos: (G, M, 2); alive: (G, M) bool; actions: (S, k) int32 robot action sequences
    (the same for every game); a `LEAD` step is decided per game by `leading` from the
    predicted positions of the human `target` (G,) int32, at game step t + i, leading it
    towards `toward` (G, 2) if given (`LeadMacro.action`).
    Returns (k, S, G, A, 2) positions at steps t + 1 .. t + k, clipped to the canvas. All
    sequences run at once (vmap), the k steps in a scan.
    """
    r, h, a = config.robot_index, config.n_humans, config.n_agents
    if leading is not None and target is None:
        from lfg.errors import LfgError

        raise LfgError("target", "the lead macro needs the target human of every game")
    g = pos.shape[0]
    # Without the robot, a human the graph has following the robot heads for its goal.
    own = jnp.where(goal[:, :h] >= 0, a + goal[:, :h], -1)
    base = jnp.where(leader[:, :h] == r, own, leader[:, :h])

    def robot_action(act: jax.Array, p: jax.Array, head: jax.Array, i: jax.Array) -> jax.Array:
        act = jnp.broadcast_to(act, (g,))
        if leading is None:
            return act
        led = leading.action(
            p[:, r],
            pick_rows(p, target),
            pick_rows(head, target),
            goal_pos,
            alive,
            t + i,
            toward,
        )
        return jnp.where(act == LEAD, led, act)

    def one_sequence(seq: jax.Array) -> jax.Array:
        def step(carry, xs):
            act, i = xs
            p, head, follows_robot = carry
            act = robot_action(act, p, head, i)  # (G,)
            r_move = config.robot_speed * _DELTA[act]  # (G, 2)
            lead = jnp.where(follows_robot, r, base)
            lead = jnp.concatenate([lead, leader[:, h:]], axis=1)
            d_h = human_step(p, lead, goal, goal_pos, alive, vel[:, :h], config, rm)
            new = p.at[:, :h].add(d_h).at[:, r].add(r_move)
            new = jnp.clip(new, 0.0, config.canvas)
            head = (1 - rm.heading_decay) * head + rm.heading_decay * (new[:, :h] - p[:, :h])
            if rm.onset:
                # The surrogate of the follow onset: the robot walks on close ahead.
                to_r = new[:, r : r + 1] - new[:, :h]  # (G, H, 2)
                dist = jnp.linalg.norm(to_r, axis=-1)
                r_head = jnp.broadcast_to(r_move[:, None], to_r.shape)
                moving = (jnp.linalg.norm(head, axis=-1) > 0.3) & (act != 0)[:, None]
                starts = (
                    moving
                    & (dist < rm.follow_range)
                    & (_cos(head, to_r) > rm.front_cos)
                    & (_cos(r_head, head) > rm.align_cos)
                    & ((r_head * to_r).sum(-1) >= 0.0)
                )
                follows_robot = (follows_robot | starts) & (dist < rm.lose_range)
            return (new, head, follows_robot), new

        init = (pos, vel[:, :h], leader[:, :h] == r)
        _, path = jax.lax.scan(step, init, (seq, jnp.arange(seq.shape[0])))
        return path  # (k, G, A, 2)

    return jnp.moveaxis(jax.vmap(one_sequence)(actions), 0, 1)
