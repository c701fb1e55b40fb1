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
from lfg.model.preprocess import PairInputs, build_pairs, full_scores, full_to_candidate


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


def due(params: ModelParams, state: StreamState) -> Array:
    """() bool: the next raw step `step` consumes is a model observation."""
    return state.t % params.config.downsample == 0


def count_step(state: StreamState, consumed: StreamState) -> StreamState:
    """`state` (after the next raw step's observation, if due) with that step counted;
    `consumed` is the state before it."""
    return eqx.tree_at(lambda s: s.t, state, consumed.t + 1)


def _when_due(params: ModelParams, state: StreamState, observe_fn) -> tuple[StreamState, Array]:
    """Run `observe_fn` on every `downsample`-th raw step, then count the step."""
    new = jax.lax.cond(due(params, state), observe_fn, lambda s: s, state)
    new = count_step(new, state)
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


def _gates(cell, x: Array, h: Array, c: Array, hp_variant: Array | None) -> tuple[Array, Array]:
    """One LSTM step of flat rows (x (N, F) raw-normalised, h, c (N, H)). hp_variant: the
    recurrent projection of the trailing rows when it is known (shared by the variants),
    so that only the leading rows' is computed."""
    xp = cell.project_inputs(x)
    if hp_variant is None:
        return cell.step(xp, h, c)
    n_head = h.shape[0] - hp_variant.shape[0]
    hp = jnp.concatenate([cell.project_hidden(h[:n_head]), hp_variant])
    return cell.step_projected(xp, hp, c)


def rows_after_variants(
    params: ModelParams,
    state: StreamState,
    agent_pos: Array,
    valid: tuple[bool | Array, ...],
    agent_present: Array,
    goal_alive: Array,
    rows: Array,
    agent_row: bool,
) -> Array:
    """Scores of a few follower rows after S more observations of N variants of G games
    that differ only in the last agent's position (the robot: the planner's actions).

    agent_pos: (S, N, G, A, 2) positions at the next S observations (the other agents
    the same in every variant); valid: S bools (True, or () bool arrays), observation s
    happens (valid ones first; with none the scores stay `state.w`); agent_present
    (G, A), goal_alive (G, M): the same at every observation; rows: (G, R) int32
    followers other than the last agent; agent_row: the last agent's row too. Returns
    (N, G, A, A + M) with those rows' scores, exactly those of `observe` on the N x G
    stacked games (every pair is its own LSTM, a row's softmax is over its own
    candidates); the other rows are zero.

    Only what the rows need is advanced: their pairs whose candidate is not the last
    agent are the same in every variant and run once; the last agent's pairs run per
    variant. All pairs of an observation form one P-P and one P-E batch (two big matmuls
    each instead of many small ones). At the first observation every variant starts from
    the same LSTM state, so the recurrent half of the gates is computed once for all.
    """
    net, cfg = params.net, params.config
    s_obs, n_v, n_g, n_a = agent_pos.shape[:4]
    n_m, n_r = state.goal_pos.shape[1], rows.shape[1]
    last = n_a - 1  # in every row i < last, the last agent is the last P-P candidate
    fv = lambda x: jnp.broadcast_to(x, (n_v,) + x.shape).reshape((n_v * n_g,) + x.shape[1:])  # noqa: E731
    flat = lambda x: x.reshape(-1, x.shape[-1])  # noqa: E731
    cat = lambda xs: jnp.concatenate([flat(x) for x in xs])  # noqa: E731
    gi = jnp.arange(n_g)[:, None]
    me = jnp.full((n_v * n_g, 1), last, jnp.int32)
    rows_v, present_v, alive_v = fv(rows), fv(agent_present), fv(goal_alive)
    goals_v = fv(state.goal_pos)

    # Flat batches, shared rows first: P-P = [(G, R, A - 2) | (N, G, Q)] where the Q per
    # variant are the rows' pair with the last agent, then the last agent's A - 1;
    # P-E = [(G, R, M) | (N, G, M) the last agent's].
    def split(h_pp, h_pe):
        mine_pp = h_pp[gi, rows]  # (G, R, A - 1, H)
        var_pp = [mine_pp[:, :, -1]] + ([h_pp[:, last]] if agent_row else [])
        var_pp = jnp.concatenate(var_pp, 1)  # (G, Q, H)
        var_pe = h_pe[:, last] if agent_row else h_pe[:, :0, 0]  # (G, M or 0, H)
        return (flat(mine_pp[:, :, :-1]), var_pp), (flat(h_pe[gi, rows]), var_pe)

    (h1s, h1v), (h2s, h2v) = split(state.lstm.h_pp, state.lstm.h_pe)
    (c1s, c1v), (c2s, c2v) = split(state.lstm.c_pp, state.lstm.c_pe)
    h1, c1 = cat([h1s, fv(h1v)]), cat([c1s, fv(c1v)])
    h2, c2 = cat([h2s, fv(h2v)]), cat([c2s, fv(c2v)])
    # The recurrent projections of the per-variant rows at the first observation.
    hp_v = tuple(flat(fv(cell.project_hidden(h))) for cell, h in ((net.pp, h1v), (net.pe, h2v)))
    n1, n3 = h1s.shape[0], h2s.shape[0]

    prev_pos, prev_present = fv(state.prev_pos), fv(state.prev_present)
    inv = jnp.asarray(full_to_candidate(n_a, n_m))
    w = jnp.broadcast_to(state.w, (n_v,) + state.w.shape).reshape((n_v * n_g,) + state.w.shape[1:])

    def observe(carry, pos_s, valid_s, first):
        h1, c1, h2, c2, w, prev_pos, prev_present = carry
        p = jnp.where(present_v[..., None], pos_s.reshape(n_v * n_g, n_a, 2), 0.0)
        prev = jnp.where(prev_present[..., None], prev_pos, p)
        args = (cfg.features, cfg.downsample, p, prev, present_v, goals_v, alive_v)
        mine = build_pairs(*args, rows_v)  # (N * G, R, C) every variant (cheap)
        var_pp, x_pe = [mine.x_pp[:, :, -1]], [mine.x_pe[:n_g]]
        if agent_row:
            robot = build_pairs(*args, me)  # (N * G, 1, C)
            var_pp.append(robot.x_pp[:, 0])
            x_pe.append(robot.x_pe[:, 0])
        x_pp = [mine.x_pp[:n_g, :, :-1], jnp.concatenate(var_pp, 1)]
        x1, x2 = params.norm.apply(PairInputs(cat(x_pp), None, cat(x_pe), None))
        # At the first observation every variant's rows start from the same state: shared
        # W_h h.
        h1n, c1n = _gates(net.pp, x1, h1, c1, hp_v[0] if first else None)
        h2n, c2n = _gates(net.pe, x2, h2, c2, hp_v[1] if first and agent_row else None)
        l1 = h1n @ net.head_pp + net.bias[0]
        l2 = h2n @ net.head_pe + net.bias[1]
        # Each row's logits in its candidate order: other agents, the last agent, goals.
        lv = l1[n1:].reshape(n_v * n_g, -1)  # (N * G, Q)
        logits = [
            jnp.concatenate(
                [
                    fv(l1[:n1].reshape(n_g, n_r, n_a - 2)),
                    lv[:, :n_r, None],
                    fv(l2[:n3].reshape(n_g, n_r, n_m)),
                ],
                -1,
            )
        ]
        masks, idx = [candidate_mask(mine)], [rows_v]
        if agent_row:
            logits.append(
                jnp.concatenate([lv[:, n_r:], l2[n3:].reshape(n_v * n_g, n_m)], -1)[:, None]
            )
            masks.append(candidate_mask(robot))
            idx.append(me)
        w_new = jnp.zeros_like(w)
        for lg, mask, f in zip(logits, masks, idx, strict=True):
            w_c = masked_softmax(lg, mask)  # (N * G, R or 1, C)
            t = inv[f]  # (N * G, R or 1, A + M)
            w_f = jnp.where(t >= 0, jnp.take_along_axis(w_c, jnp.maximum(t, 0), -1), 0.0)
            w_new = w_new.at[jnp.arange(n_v * n_g)[:, None], f].set(w_f)
        new = (h1n, c1n, h2n, c2n, w_new, p, present_v)
        if valid_s is not True:  # an observation the horizon may not reach
            new = tuple(jnp.where(valid_s, a, b) for a, b in zip(new, carry, strict=True))
        return new

    carry = (h1, c1, h2, c2, w, prev_pos, prev_present)
    if s_obs:
        carry = observe(carry, agent_pos[0], valid[0], True)
    if s_obs > 1:
        # The later observations are one program, looped: unrolled, they were most of the
        # planner's compiled size (and of its compile time).
        rest = valid[1:]
        if all(v is True for v in rest):
            body = lambda c, x: (observe(c, x, True, False), None)  # noqa: E731
            carry, _ = jax.lax.scan(body, carry, agent_pos[1:])
        else:
            body = lambda c, x: (observe(c, x[0], x[1], False), None)  # noqa: E731
            ok = jnp.stack([jnp.asarray(v, bool) for v in rest])
            carry, _ = jax.lax.scan(body, carry, (agent_pos[1:], ok))
    w = carry[4]
    return w.reshape((n_v, n_g) + w.shape[1:])
