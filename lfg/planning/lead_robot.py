"""`lead_from_ahead`: the edge task's scripted leader (ours), a baseline without a model.

It plays the planner's closed-loop lead macro (`plan_lead.LeadMacro`) at every step on the
task's human: it gets ahead of the human and walks on, turning it away from its goal. It
reads only positions and their smoothed history. It shows what leading alone achieves, and
so how much of the gap between the model-based planners and a human who follows is theirs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.state import GameState
from lfg.planning.motion import batch_first_positions, pick_rows
from lfg.planning.plan_lead import LeadMacro
from lfg.planning.task import TaskSpec


class LeadMemory(eqx.Module):
    """target: (G,) int32 the human to lead; vel: (G, 2) its smoothed velocity."""

    target: jax.Array
    vel: jax.Array


@dataclass(frozen=True)
class LeadRobot:
    """Always the lead macro, on `task.target_human` (human 0 where the task names none).

    Attributes:
        macro: the lead macro's settings.
        vel_decay: weight of the newest step in the target's velocity estimate (as the
            planner's `vel_decay`).
    """

    macro: LeadMacro = field(default_factory=LeadMacro)
    vel_decay: float = 0.2

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> LeadMemory:
        if state.t.ndim != 1:
            raise LfgError("state", "lead_from_ahead takes a batch-last state with one batch axis")
        g = state.t.shape[0]
        target = jnp.broadcast_to(jnp.maximum(task.target_human, 0), (g,)).astype(jnp.int32)
        return LeadMemory(target, jnp.zeros((g, 2), jnp.float32))

    def act(self, key, rs: LeadMemory, state: GameState, config: GameConfig):
        pos = batch_first_positions(state)  # (G, A, 2)
        now = pick_rows(jnp.moveaxis(state.agent_vel, -1, 0), rs.target)
        vel = (1 - self.vel_decay) * rs.vel + self.vel_decay * now
        action = self.macro.action(
            pos[:, config.robot_index],
            pick_rows(pos, rs.target),
            vel,
            jnp.moveaxis(state.goal_pos, -1, 0),
            jnp.moveaxis(state.goal_alive, -1, 0),
            state.t,
        )
        return action, LeadMemory(rs.target, vel)
