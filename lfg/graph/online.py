"""The online leader-follower graph of live games: updated every step, batched over games.

    graph = OnlineGraph.start(model, goal_pos, n_agents)        # G games
    for t in range(T):
        graph = graph.update(agent_pos[:, t], present[:, t], alive[:, t])
        graph.w, graph.leader, graph.goal, graph.influential    # (G, ...) arrays

Each update advances the streaming leadership model (O(pairs) per game, the LSTM states
of every (follower, candidate) pair are carried, no history is re-read) and prunes the
new scores to the greedy maximum-likelihood graph G*, with every agent's ultimate goal
and the most influential leader, all in one jitted call.

`OnlineGraph.from_params` and `most_influential` are the jittable pieces the Eq. 2
planner (`lfg.planning.LFGPolicy`) builds on: it holds the real game's graph.
"""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError, check_int
from lfg.graph.greedy import prune_greedy_unchecked
from lfg.graph.inference import most_influential_leader_unchecked, ultimate_goal_unchecked
from lfg.graph.initiators import INITIATOR_MIN_CONFIDENCE, drop_unsure_leaders


class OnlineGraph(eqx.Module):
    """The graphs of G live games after the latest step.

    Attributes:
        params: the leadership model's `ModelParams`.
        stream: the model's `StreamState` (LSTM states of every pair of every game).
        w: (G, A, A + M) current scores. leader: (G, A) int32 greedy G* leader columns
            (-1: an initiator, only when M = 0; all -1 before the first update).
        goal: (G, A) int32 ultimate goal of every agent (goal index, -1 if none).
        influential: (G,) int32 the agent with the most transitive followers (-1: none).
        steps: number of updates so far.
        min_confidence: with no goals (M = 0), agents whose top score is less sure than
            this lead themselves (`lfg.graph.initiators`); unused when M >= 1.
    """

    params: Any
    stream: Any
    w: jax.Array
    leader: jax.Array
    goal: jax.Array
    influential: jax.Array
    steps: jax.Array
    min_confidence: float = eqx.field(static=True, default=INITIATOR_MIN_CONFIDENCE)

    @classmethod
    def from_params(cls, params: Any, goal_pos: jax.Array, n_agents: int) -> OnlineGraph:
        """`start` from a model's `ModelParams`; jittable, no checks (goal_pos (G, M, 2))."""
        from lfg.model import streaming

        return cls._empty(params, streaming.init_stream(params, goal_pos, n_agents), n_agents)

    @classmethod
    def start(
        cls,
        model: Any,
        goal_pos: Any,
        n_agents: int,
        min_confidence: float = INITIATOR_MIN_CONFIDENCE,
    ) -> OnlineGraph:
        """Empty graphs for G games: goal_pos (G, M, 2), M >= 0 (M = 0: data without
        goals, every agent follows an agent or is an initiator, leader -1); `model` a
        `LeadershipModel`; `min_confidence` the initiator rule of goal-less data
        (`lfg.graph.initiators`, 0 turns it off)."""
        if not hasattr(model, "init_stream"):
            raise LfgError("model", f"expected a LeadershipModel, got {type(model).__name__}")
        gp = np.asarray(goal_pos, np.float32)
        if gp.ndim != 3 or gp.shape[-1] != 2:
            raise LfgError("goal_pos", f"expected shape (G, M, 2), got {gp.shape}")
        if not np.isfinite(gp).all():
            raise LfgError("goal_pos", "contains NaN or infinite positions")
        check_int(n_agents, "n_agents")
        mc = min_confidence
        if not isinstance(mc, int | float) or isinstance(mc, bool) or not 0 <= mc <= 1:
            raise LfgError("min_confidence", f"must be a number in [0, 1], got {mc!r}")
        graph = cls.from_params(model.params, jnp.asarray(gp), int(n_agents))
        return _with_confidence(graph, float(mc))

    @classmethod
    def _empty(cls, params: Any, stream: Any, n_agents: int) -> OnlineGraph:
        g, m = stream.goal_pos.shape[:2]
        a = n_agents
        none = jnp.full((g, a), -1, jnp.int32)
        return cls(
            params=params,
            stream=stream,
            w=jnp.zeros((g, a, a + m)),
            leader=none,
            goal=none,
            influential=jnp.full((g,), -1, jnp.int32),
            steps=jnp.zeros((), jnp.int32),
        )

    def update(self, agent_pos: Any, agent_present: Any = None, goal_alive: Any = None):
        """Consume one raw step of every game: agent_pos (G, A, 2), agent_present (G, A)
        bool (default all), goal_alive (G, M) bool (default all). Returns the new graph."""
        pos = jnp.asarray(agent_pos, jnp.float32)
        g, a = self.leader.shape
        m = self.w.shape[-1] - a
        if pos.shape != (g, a, 2):
            raise LfgError("agent_pos", f"expected shape {(g, a, 2)}, got {tuple(pos.shape)}")
        present = jnp.ones((g, a), bool) if agent_present is None else jnp.asarray(agent_present)
        alive = jnp.ones((g, m), bool) if goal_alive is None else jnp.asarray(goal_alive)
        if present.shape != (g, a):
            raise LfgError("agent_present", f"expected shape {(g, a)}, got {present.shape}")
        if alive.shape != (g, m):
            raise LfgError("goal_alive", f"expected shape {(g, m)}, got {alive.shape}")
        return _update(self, pos, present.astype(bool), alive.astype(bool))

    def most_influential(
        self,
        exclude_goal: int | jax.Array = -1,
        exclude_mask: jax.Array | None = None,
        min_followers: int | jax.Array = 0,
    ) -> jax.Array:
        """(G,) int32 the most influential leader of G* under constraints; jittable.

        exclude_goal: goal index g (broadcast against (G, A), e.g. (G, 1)): agents whose
        ultimate goal (`goal`) is g are neither returned nor counted as followers; -1 none.
        exclude_mask: (G, A) bool agents never returned nor counted. min_followers: the
        fewest followers an agent needs. Ties as `influential` (the summed scores `w` of
        its followers, then the lower index); with no constraint this is `influential`.
        -1 where no agent is eligible.
        """
        a = self.leader.shape[-1]
        g_star = jnp.asarray(exclude_goal)
        bound = (g_star >= 0) & (self.goal == g_star)
        excl = bound if exclude_mask is None else bound | jnp.asarray(exclude_mask, bool)
        return most_influential_leader_unchecked(
            self.leader, a, exclude_mask=excl, w=self.w, min_followers=min_followers
        )


@eqx.filter_jit
def _update(graph: OnlineGraph, pos, present, alive) -> OnlineGraph:
    from lfg.model import streaming

    a = pos.shape[1]

    def observe(graph: OnlineGraph):
        stream, w = streaming.observe(graph.params, graph.stream, pos, present, alive)
        leader = prune_greedy_unchecked(drop_unsure_leaders(w, graph.min_confidence))
        goal = ultimate_goal_unchecked(leader, a)
        best = most_influential_leader_unchecked(leader, a, w=w)
        return stream, w, leader, goal, best

    def hold(graph: OnlineGraph):
        # Between model observations (`streaming.step`) the scores stay, and so does
        # their G*: nothing to prune again.
        return graph.stream, graph.stream.w, graph.leader, graph.goal, graph.influential

    due = streaming.due(graph.params, graph.stream)
    stream, w, leader, goal, best = jax.lax.cond(due, observe, hold, graph)
    stream = streaming.count_step(stream, graph.stream)
    return OnlineGraph(
        graph.params, stream, w, leader, goal, best, graph.steps + 1, graph.min_confidence
    )


def _with_confidence(graph: OnlineGraph, min_confidence: float) -> OnlineGraph:
    return OnlineGraph(
        graph.params, graph.stream, graph.w, graph.leader, graph.goal, graph.influential,
        graph.steps, min_confidence,
    )  # fmt: skip
