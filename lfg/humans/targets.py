"""How a task-mode human picks and changes its target goal (not in the paper).

Each rule is a small strategy with `initial` and `update`. See docs/game.md for why the
default is `SocialTarget`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.params import is_zero, settings_pytree
from lfg.game.state import GameState

_INF = 1e9


def _check_nonnegative(rule: object, names: tuple[str, ...]) -> None:
    for name in names:
        v = getattr(rule, name)
        if isinstance(v, bool) or not (isinstance(v, int | float) and v >= 0):
            raise LfgError(name, f"must be a number >= 0, got {v!r}")


def goal_distances(state: GameState, config: GameConfig) -> jax.Array:
    """(H, M, *B) distance from each human to each goal; dead goals are infinitely far."""
    h = config.n_humans
    d = state.agent_pos[:h, None] - state.goal_pos[None]
    dist = jnp.sqrt(d[:, :, 0] ** 2 + d[:, :, 1] ** 2)
    return jnp.where(state.goal_alive[None], dist, _INF)


def switch_with_hysteresis(target: jax.Array, cost: jax.Array, margin: float) -> jax.Array:
    """Move to the cheapest goal only if it beats the current one by more than `margin`.

    target: (H, *B); cost: (H, M, *B). A dead current target (cost >= _INF) always yields.
    """
    best = jnp.argmin(cost, axis=1).astype(jnp.int32)
    cur = jnp.take_along_axis(cost, target[:, None], axis=1)[:, 0]
    low = jnp.min(cost, axis=1)
    return jnp.where((low < cur - margin) | (cur >= _INF), best, target)


class TargetRule(Protocol):
    def initial(self, key: jax.Array, state: GameState, config: GameConfig) -> jax.Array:
        """(H, *B) int32 goal index each human starts with."""
        ...

    def update(
        self,
        key: jax.Array,
        target: jax.Array,
        heading: jax.Array,
        wait: jax.Array,
        state: GameState,
        config: GameConfig,
        leader: jax.Array | None = None,
    ) -> jax.Array:
        """(H, *B) new goal index, given agents' smoothed headings (A, 2, *B), the steps
        each human has waited at each goal (H, M, *B) and the agent each follows (H, *B),
        -1 for none."""
        ...


@settings_pytree
@dataclass(frozen=True)
class FixedTarget:
    """A target drawn uniformly at reset and kept (no influence at all)."""

    def initial(self, key, state, config):
        shape = (config.n_humans,) + state.t.shape
        return jax.random.randint(key, shape, 0, config.n_goals, jnp.int32)

    def update(self, key, target, heading, wait, state, config, leader=None):
        return target


@settings_pytree
@dataclass(frozen=True)
class NearestTarget:
    """The nearest live goal, switched only when another is nearer by `hysteresis` units.

    Others influence it only indirectly (their repulsion and the crowd pull move the human).
    """

    hysteresis: float = 20.0

    def __post_init__(self) -> None:
        _check_nonnegative(self, ("hysteresis",))

    def initial(self, key, state, config):
        return jnp.argmin(goal_distances(state, config), axis=1).astype(jnp.int32)

    def update(self, key, target, heading, wait, state, config, leader=None):
        return switch_with_hysteresis(target, goal_distances(state, config), self.hysteresis)


@settings_pytree
@dataclass(frozen=True)
class SocialTarget:
    """Nearest goal, discounted by where nearby agents (the robot too) are heading.

    cost_g = dist(i, g) + crowd * dist(c_i, g)
             - weight * sum_{j != i} exp(-dist(i, j) / range) * vote_j(g)
             - leader_weight * vote_{l_i}(g)
             + impatience * wait_{i,g},     vote_j(g) = max(0, cos(v_j, g - q_j))

    v_j is agent j's smoothed heading, c_i the centre of the other agents, l_i the agent i
    follows (if any). A human switches when another goal's cost is lower by more than
    `hysteresis`. So the goal its leader walks towards becomes a follower's own (the paper's
    transitivity: it follows "agent j's believed ultimate goal"; real people walking
    together leave a scene by the same exit far more often than strangers do,
    docs/humans-fit.md); agents it does not follow sway it with `weight` (fitted to real
    pedestrians: 0, they do not turn towards where strangers head); and a human left
    waiting alone at its goal slowly gives up on it in favour of where the others are
    (without this, teams split over several goals wait forever). wait_{i,g} counts the
    steps i has waited at g (`TaskHumans`); it is kept after i leaves, so a human who gave
    up on a goal does not turn back to it.
    """

    weight: float = 0.0
    range: float = 80.0
    crowd: float = 0.5
    impatience: float = 1.0
    hysteresis: float = 20.0
    leader_weight: float = 100.0

    def __post_init__(self) -> None:
        _check_nonnegative(self, ("weight", "crowd", "impatience", "hysteresis", "leader_weight"))
        if not (isinstance(self.range, int | float) and self.range > 0):
            raise LfgError("range", f"must be > 0, got {self.range!r}")

    def initial(self, key, state, config):
        return jnp.argmin(goal_distances(state, config), axis=1).astype(jnp.int32)

    def cost(
        self,
        heading: jax.Array,
        state: GameState,
        config: GameConfig,
        leader: jax.Array | None = None,
    ) -> jax.Array:
        h, a = config.n_humans, config.n_agents
        nb = state.t.ndim
        dist = goal_distances(state, config)
        to_goal = state.goal_pos[None] - state.agent_pos[:, None]  # (A, M, 2, *B)
        norm_g = jnp.sqrt(to_goal[:, :, 0] ** 2 + to_goal[:, :, 1] ** 2)
        norm_v = jnp.sqrt(heading[:, 0] ** 2 + heading[:, 1] ** 2)  # (A, *B)
        dot = (to_goal * heading[:, None]).sum(axis=2)
        cos = dot / jnp.maximum(norm_g * norm_v[:, None], 1e-9)
        vote = jnp.maximum(cos, 0.0) * state.goal_alive[None]  # (A, M, *B)
        dij = state.agent_pos[:h, None] - state.agent_pos[None]  # (H, A, 2, *B)
        dij = jnp.sqrt(dij[:, :, 0] ** 2 + dij[:, :, 1] ** 2)
        kern = jnp.exp(-dij / self.range)
        kern = kern * ~jnp.eye(h, a, dtype=bool).reshape((h, a) + (1,) * nb)
        social = (kern[:, :, None] * vote[None]).sum(axis=1)  # (H, M, *B)
        w = kern > 0
        wsum = jnp.maximum(w.sum(axis=1), 1)
        centre = (w[:, :, None] * state.agent_pos[None]).sum(axis=1) / wsum[:, None]  # (H,2,*B)
        dc = centre[:, None] - state.goal_pos[None]
        crowd = jnp.sqrt(dc[:, :, 0] ** 2 + dc[:, :, 1] ** 2)
        cost = dist + self.crowd * crowd - self.weight * social
        # A traced weight is never known to be 0: the term is then computed, times 0.
        if leader is not None and not is_zero(self.leader_weight):
            lead_vote = jnp.zeros_like(cost)
            for j in range(a):
                lead_vote = jnp.where((leader == j)[:, None], vote[j][None], lead_vote)
            cost = cost - self.leader_weight * lead_vote
        return cost

    def update(self, key, target, heading, wait, state, config, leader=None):
        cost = self.cost(heading, state, config, leader) + self.impatience * wait
        return switch_with_hysteresis(target, cost, self.hysteresis)


TARGET_RULES = {"social": SocialTarget, "nearest": NearestTarget, "fixed": FixedTarget}
