"""Assigned-leader humans (training and evaluation data, paper Sec. III-A).

Agent i is attracted (weight 1) to its leader l_i, an agent or a goal, and repelled
(weight 1) by every other agent and live goal. The leader never changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.bodies import blocked_moves, contact_distance, has_bodies
from lfg.game.config import GameConfig
from lfg.game.core import agent_speeds
from lfg.game.state import GameState
from lfg.humans.avoid import avoid_bodies
from lfg.humans.fields import gather_cols, obstacle_weights, one_hot_cols
from lfg.humans.leaders import sample_leaders
from lfg.humans.noise import NoiseConfig, choose_action
from lfg.humans.potential import FieldConfig, force, greedy_action


def leaders_leader(leader: jax.Array) -> jax.Array:
    """(H, *B) the leader column of each human's leader (H, *B); a leader that is not one
    of the H humans (a goal, the robot) stands for itself."""
    h = leader.shape[0]
    # All humans at once (no per-human stack, which XLA:CPU makes a branchy loop).
    ll = leader
    for j in range(h):
        ll = jnp.where(leader == j, leader[j][None], ll)
    return ll


class AssignedState(eqx.Module):
    """leader: (H, *B) int32 leader column of each human; side: (H, *B) int32 the last
    sidestep round another agent's body, 0 if none (`lfg.humans.avoid`; default zeros)."""

    leader: jax.Array
    side: jax.Array

    def __init__(self, leader: jax.Array, side: jax.Array | None = None) -> None:
        self.leader = jnp.asarray(leader, jnp.int32)
        self.side = jnp.zeros_like(self.leader) if side is None else jnp.asarray(side, jnp.int32)


@dataclass(frozen=True)
class AssignedLeaderHumans:
    """Humans that move toward a fixed assigned leader (potential field, Eq. 1).

    Attributes:
        field: potential-field constants.
        noise: optional action noise.
        theta_leader: attraction weight of the leader.
        theta_repel: repulsion weight of every other entity.
        leader_agent_repels: a leader that is an agent also repels its follower, so the
            follower settles a few units behind it (docs/game.md).
        make_way: a follower that stands in the path of its walking leader (ahead of it,
            nearer than this, less than a body width off its line) steps aside, out of its
            way, as people do for the one they wait for; with bodies it would otherwise
            block its leader, which cannot walk through it. 0 never (v1).
    """

    field: FieldConfig = dc_field(default_factory=FieldConfig)
    noise: NoiseConfig = dc_field(default_factory=NoiseConfig)
    theta_leader: float = 1.0
    theta_repel: float = 1.0
    leader_agent_repels: bool = True
    make_way: float = 15.0

    def __post_init__(self) -> None:
        if not (isinstance(self.make_way, int | float) and self.make_way >= 0):
            raise LfgError("make_way", f"must be >= 0, got {self.make_way!r}")

    def init(self, key: jax.Array, state: GameState, config: GameConfig) -> AssignedState:
        """Leaders drawn uniformly among valid structures over the humans and goals.

        (Pass your own `AssignedState` to choose leaders, e.g. balanced ones.)
        """
        n = max(1, int(jnp.size(state.t)))
        lead = sample_leaders(key, config.n_humans, config.n_goals, n)
        # Goal columns of a humans-only structure shift by the robot, if any.
        lead = jnp.where(lead >= config.n_humans, lead + int(config.has_robot), lead)
        return AssignedState(leader=lead.reshape((config.n_humans,) + state.t.shape))

    def act(self, key, hstate: AssignedState, state: GameState, config: GameConfig):
        h = config.n_humans
        ents = state.entity_pos()
        target = gather_cols(ents, hstate.leader)[:, None]
        w_att = jnp.full((h, 1) + state.t.shape, self.theta_leader, jnp.float32)
        not_obs = one_hot_cols(hstate.leader, config.n_entities) > 0
        if self.leader_agent_repels:
            # Only a goal leader stops being an obstacle: an agent followed is still kept at
            # a distance, which is what stops a follower from shoving its leader away.
            not_obs = not_obs & (hstate.leader >= config.n_agents)[:, None]
        w_rep = self.theta_repel * obstacle_weights(state, config, not_obs)
        f = force(state.agent_pos[:h], target, w_att, ents, w_rep, self.field)
        act = choose_action(key, f, self.field, self.noise)
        if self.make_way > 0 and has_bodies(config):
            act = self.step_aside(act, hstate.leader, state, config)
        if not has_bodies(config):
            return act, hstate
        speeds = agent_speeds(config)[:h]
        blocked = blocked_moves(state.agent_pos, speeds, config)
        leader = one_hot_cols(hstate.leader, config.n_agents) > 0
        by_leader = blocked_moves(state.agent_pos, speeds, config, only=leader)
        act, side = avoid_bodies(act, f, blocked, hstate.side, by_leader)
        return act, AssignedState(hstate.leader, side)

    def step_aside(self, act, leader, state: GameState, config: GameConfig):
        """Actions with followers in their leader's way moved out of it.

        The leader's way is the line from it to its own leader (the point it walks to);
        a leader within two body widths of that point has arrived and has no way.
        """
        h = config.n_humans
        ents = state.entity_pos()
        lead_xy = gather_cols(ents, leader)
        towards = gather_cols(ents, leaders_leader(leader)) - lead_xy
        norm = jnp.sqrt(towards[:, 0] ** 2 + towards[:, 1] ** 2)
        ux = towards[:, 0] / jnp.maximum(norm, 1e-6)
        uy = towards[:, 1] / jnp.maximum(norm, 1e-6)
        rel = state.agent_pos[:h] - lead_xy
        along = rel[:, 0] * ux + rel[:, 1] * uy
        lateral = ux * rel[:, 1] - uy * rel[:, 0]  # > 0: to the leader's left
        contact = contact_distance(config)
        in_way = (
            (leader < h)
            & (norm > 2 * contact)
            & (along > 0)
            & (along < self.make_way)
            & (jnp.abs(lateral) < contact)
        )
        # Out to the side it already leans to; on the line, to the leader's right.
        left = lateral > 0
        px = jnp.where(left, -uy, uy)
        py = jnp.where(left, ux, -ux)
        aside = greedy_action(jnp.stack([px, py], axis=1), self.field)
        return jnp.where(in_way, aside, act)

    def leaders(self, hstate: AssignedState, state: GameState, config: GameConfig):
        return hstate.leader
