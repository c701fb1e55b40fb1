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

from lfg.game.config import GameConfig
from lfg.game.state import GameState
from lfg.humans.fields import gather_cols, obstacle_weights, one_hot_cols
from lfg.humans.leaders import sample_leaders
from lfg.humans.noise import NoiseConfig, choose_action
from lfg.humans.potential import FieldConfig, force


class AssignedState(eqx.Module):
    """leader: (H, *B) int32 leader column of each human."""

    leader: jax.Array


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
    """

    field: FieldConfig = dc_field(default_factory=FieldConfig)
    noise: NoiseConfig = dc_field(default_factory=NoiseConfig)
    theta_leader: float = 1.0
    theta_repel: float = 1.0
    leader_agent_repels: bool = True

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
        return choose_action(key, f, self.field, self.noise), hstate

    def leaders(self, hstate: AssignedState, state: GameState, config: GameConfig):
        return hstate.leader
