"""Streaming inference: carry every (follower, candidate) LSTM state forward online.

The streaming state is an immutable pytree. `observe` consumes one model observation
(one down-sampled timestep) for a batch of games and costs O(games x pairs). `step`
consumes raw game steps: it calls `observe` on raw steps 0, k, 2k, ... (k = the model's
down-sampling factor) and otherwise returns the last scores unchanged, so feeding every
raw step of a game gives, at raw step t, exactly the whole-sequence score of the last
observation at or before t (`LeadershipModel.scores`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array

from lfg.model.network import (
    LSTMState,
    ModelParams,
    candidate_mask,
    masked_softmax,
    step_logits,
    zero_lstm_state,
)
from lfg.model.preprocess import PairInputs, build_pairs, full_scores


class StreamState(eqx.Module):
    """Online state of G games with A agents and M goals.

    Attributes:
        lstm: per-pair LSTM states, (G, A, A - 1, H) for P-P and (G, A, M, H) for P-E.
        prev_pos: (G, A, 2) agent positions at the last observation (0 where absent).
        prev_present: (G, A) bool, agent present at the last observation (False at start).
        goal_pos: (G, M, 2) stationary goal positions.
        w: (G, A, A + M) the latest leadership scores (zeros before the first observation).
        t: () int32 raw steps consumed by `step` (all games advance together).
    """

    lstm: LSTMState
    prev_pos: Array
    prev_present: Array
    goal_pos: Array
    w: Array
    t: Array


def init_stream(params: ModelParams, goal_pos: Array, n_agents: int) -> StreamState:
    """A fresh state for games with these goals and `n_agents` agents."""
    goal_pos = jnp.asarray(goal_pos, jnp.float32)
    n_g, n_m = goal_pos.shape[:2]
    hd = params.config.hidden
    return StreamState(
        lstm=zero_lstm_state((n_g, n_agents), n_agents - 1, n_m, hd),
        prev_pos=jnp.zeros((n_g, n_agents, 2), jnp.float32),
        prev_present=jnp.zeros((n_g, n_agents), bool),
        goal_pos=goal_pos,
        w=jnp.zeros((n_g, n_agents, n_agents + n_m), jnp.float32),
        t=jnp.asarray(0, jnp.int32),
    )


def _all_pairs(
    params: ModelParams,
    state: StreamState,
    agent_pos: Array,
    agent_present: Array,
    goal_alive: Array,
) -> tuple[Array, PairInputs]:
    """(positions with absent agents at 0, features of every pair) for one observation."""
    cfg = params.config
    n_g, n_a = agent_pos.shape[:2]
    pos = jnp.where(agent_present[..., None], agent_pos, 0.0).astype(jnp.float32)
    prev = jnp.where(state.prev_present[..., None], state.prev_pos, pos)
    followers = jnp.broadcast_to(jnp.arange(n_a), (n_g, n_a))
    pairs = build_pairs(
        cfg.features, cfg.downsample, pos, prev, agent_present, state.goal_pos, goal_alive,
        followers,
    )  # fmt: skip
    return pos, pairs


def _finish(state: StreamState, pos, agent_present, pairs, lstm, logits) -> StreamState:
    n_a = pos.shape[1]
    w = full_scores(masked_softmax(logits, candidate_mask(pairs)), n_a, state.goal_pos.shape[1])
    return StreamState(lstm, pos, agent_present, state.goal_pos, w, state.t)


def _observe(
    params: ModelParams,
    state: StreamState,
    agent_pos: Array,
    agent_present: Array,
    goal_alive: Array,
) -> StreamState:
    pos, pairs = _all_pairs(params, state, agent_pos, agent_present, goal_alive)
    lstm, logits = step_logits(params, state.lstm, pairs)
    return _finish(state, pos, agent_present, pairs, lstm, logits)


def _when_due(params: ModelParams, state: StreamState, observe_fn) -> tuple[StreamState, Array]:
    """Run `observe_fn` on every `downsample`-th raw step, then count the step."""
    due = state.t % params.config.downsample == 0
    new = jax.lax.cond(due, observe_fn, lambda s: s, state)
    new = eqx.tree_at(lambda s: s.t, new, state.t + 1)
    return new, new.w


@eqx.filter_jit
def observe(
    params: ModelParams,
    state: StreamState,
    agent_pos: Array,
    agent_present: Array,
    goal_alive: Array,
) -> tuple[StreamState, Array]:
    """Consume one model observation of every game; returns (new state, scores)."""
    new = _observe(params, state, agent_pos, agent_present, goal_alive)
    return new, new.w


@eqx.filter_jit
def step(
    params: ModelParams,
    state: StreamState,
    agent_pos: Array,
    agent_present: Array,
    goal_alive: Array,
) -> tuple[StreamState, Array]:
    """Consume one raw game step; the LSTMs advance on every `downsample`-th call."""
    return _when_due(
        params, state, lambda s: _observe(params, s, agent_pos, agent_present, goal_alive)
    )


def _observe_variants(
    params: ModelParams,
    state: StreamState,
    agent_pos: Array,
    agent_present: Array,
    goal_alive: Array,
    agent: int,
    n_variants: int,
) -> StreamState:
    """`_observe` for N variants of G games that differ only in `agent`'s position.

    Games are stacked variant-major (N * G rows). The pairs that involve neither `agent`
    as follower nor as candidate see the same inputs in every variant, so their LSTMs are
    advanced once (on variant 0) and shared; only `agent`'s pairs run N times.
    """
    n_all, n_a = agent_pos.shape[:2]
    n_g = n_all // n_variants
    pos, pairs = _all_pairs(params, state, agent_pos, agent_present, goal_alive)
    # Shared rows: every pair of variant 0.
    head = jax.tree.map(lambda x: x[:n_g], (state.lstm, pairs))
    lstm0, logit0 = step_logits(params, *head)
    tile = lambda x: jnp.broadcast_to(x, (n_variants,) + x.shape).reshape((n_all,) + x.shape[1:])  # noqa: E731
    lstm = jax.tree.map(tile, lstm0)
    logits = tile(logit0)
    # `agent` as follower: all its candidates, every variant.
    me = slice(agent, agent + 1)
    sub_pairs = jax.tree.map(lambda x: x[:, me], pairs)
    sub_state = jax.tree.map(lambda x: x[:, me], state.lstm)
    new_me, logit_me = step_logits(params, sub_state, sub_pairs)
    lstm = jax.tree.map(lambda full, part: full.at[:, me].set(part), lstm, new_me)
    logits = logits.at[:, me].set(logit_me)
    # `agent` as the P-P candidate of every other follower i (column agent - (agent > i)).
    others = jnp.array([i for i in range(n_a) if i != agent], jnp.int32)
    cols = jnp.array([agent - (agent > i) for i in range(n_a) if i != agent], jnp.int32)
    if len(cols):
        take = lambda x: x[:, others, cols][:, :, None]  # noqa: E731
        cand_pairs = type(pairs)(
            x_pp=take(pairs.x_pp), m_pp=take(pairs.m_pp),
            x_pe=pairs.x_pe[:, others, :0], m_pe=pairs.m_pe[:, others, :0],
        )  # fmt: skip
        cand_state = LSTMState(
            take(state.lstm.h_pp), take(state.lstm.c_pp),
            state.lstm.h_pe[:, others, :0], state.lstm.c_pe[:, others, :0],
        )  # fmt: skip
        new_c, logit_c = step_logits(params, cand_state, cand_pairs)
        lstm = LSTMState(
            lstm.h_pp.at[:, others, cols].set(new_c.h_pp[:, :, 0]),
            lstm.c_pp.at[:, others, cols].set(new_c.c_pp[:, :, 0]),
            lstm.h_pe,
            lstm.c_pe,
        )
        logits = logits.at[:, others, cols].set(logit_c[:, :, 0])
    return _finish(state, pos, agent_present, pairs, lstm, logits)


def step_variants(
    params: ModelParams,
    state: StreamState,
    agent_pos: Array,
    agent_present: Array,
    goal_alive: Array,
    agent: int,
    n_variants: int,
) -> tuple[StreamState, Array]:
    """`step` for N variants of G games (stacked variant-major, N * G rows) that differ
    only in the position of agent `agent`: the pairs not involving it are computed once.
    Same result as `step` on the stacked batch (tested); call it inside a jitted function.
    """
    return _when_due(
        params,
        state,
        lambda s: _observe_variants(
            params, s, agent_pos, agent_present, goal_alive, agent, n_variants
        ),
    )
