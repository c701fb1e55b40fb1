"""A closed-loop macro-action for the sequence planner: lead the target human from ahead.

Open-loop macros (stay, dashes, walks) cannot keep the robot just ahead of a person who
turns. This macro decides each step from what the robot observes: it heads for the point
`distance` units ahead of the target along the target's heading and, once there, walks
(one move every `period` steps, about a human's speed) along that heading turned by `turn`
radians away from the live goal nearest the target, so a human who follows it is drawn off
its goal (or, given a goal to lead to, turned towards it by at most `turn`: the cooperative
task's g*). The planner scores it like any other sequence, on the predicted responses
(`plan_predict`), and executes it with the same rule on the real game (`plan_policy`).
Shapes: G games, M goals.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from lfg.game.actions import STAY
from lfg.planning.motion import axis_action, pick_rows
from lfg.planning.task import TaskSpec

# The macro's code in an action sequence; real actions are 0..4.
LEAD = 5
_TINY = 1e-6


@dataclass(frozen=True)
class LeadMacro:
    """Settings of the lead macro (defaults fitted on the tuning seeds, docs/planning.md).

    Attributes:
        distance: units ahead of the target the robot aims for (inside the default humans'
            follow range of 23.1, outside the contact distance of 6).
        turn: radians between the target's heading and the walk, away from its nearest goal.
        period: the robot walks one move every this many steps.
        reach: within this distance of the aim point the robot walks instead of dashing.
    """

    distance: float = 12.0
    turn: float = 0.5
    period: int = 5
    reach: float = 6.0

    def action(
        self,
        robot: jax.Array,
        target: jax.Array,
        heading: jax.Array,
        goal_pos: jax.Array,
        alive: jax.Array,
        t: jax.Array,
        toward: jax.Array | None = None,
    ) -> jax.Array:
        """(G,) int32 the robot's action.

        robot, target, heading: (G, 2) the robot's and the target's positions and the
        target's smoothed velocity; goal_pos (G, M, 2); alive (G, M) bool; t: the game step
        (scalar or (G,)); toward: (G, 2) a point to lead the target to (None: lead it off
        its nearest live goal).
        """
        u = heading / jnp.maximum(jnp.linalg.norm(heading, axis=-1, keepdims=True), _TINY)
        if toward is None:
            to_goal = goal_pos - target[:, None]  # (G, M, 2)
            dist = jnp.where(alive, jnp.linalg.norm(to_goal, axis=-1), jnp.inf)
            near = jnp.take_along_axis(to_goal, jnp.argmin(dist, 1)[:, None, None], axis=1)
            near = near[:, 0]
            # Turn away from the goal: against the sign of heading x (direction to the goal).
            cross = u[:, 0] * near[:, 1] - u[:, 1] * near[:, 0]
            s = jnp.where(cross > 0, -self.turn, self.turn)
        else:
            # Turn towards the point, by its angle from the heading but at most `turn`.
            to = toward - target
            angle = jnp.arctan2(u[:, 0] * to[:, 1] - u[:, 1] * to[:, 0], (u * to).sum(-1))
            s = jnp.clip(angle, -self.turn, self.turn)
        c, n = jnp.cos(s), jnp.sin(s)
        walk = jnp.stack([u[:, 0] * c - u[:, 1] * n, u[:, 0] * n + u[:, 1] * c], axis=-1)
        aim = target + self.distance * u
        gap = aim - robot
        far = jnp.linalg.norm(gap, axis=-1) > self.reach
        step = jnp.where(far[:, None], gap, walk)
        a = axis_action(step[:, 0], step[:, 1])
        # Dash to the aim point every step; walk once every `period` steps.
        moves = far | (jnp.asarray(t) % self.period == 0)
        return jnp.where(moves, a, STAY).astype(jnp.int32)


def lead_point(task: TaskSpec, goal_pos: jax.Array) -> jax.Array | None:
    """(G, 2) where the lead macro leads its human (`LeadMacro.action`'s `toward`): g* in
    the cooperative task; None (off its nearest goal) in the others. goal_pos (G, M, 2)."""
    if task.kind != "cooperative":
        return None
    g = jnp.broadcast_to(jnp.maximum(task.optimal_goal, 0), goal_pos.shape[:1])
    return pick_rows(goal_pos, g.astype(jnp.int32))
