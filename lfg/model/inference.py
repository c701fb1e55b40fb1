"""Whole-sequence scoring: every follower of every game at every observation (lax.scan)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax import Array

from lfg.model.network import (
    ModelParams,
    candidate_mask,
    masked_log_softmax,
    masked_softmax,
    sequence_logits,
)
from lfg.model.preprocess import (
    PairInputs,
    Sampled,
    build_pairs,
    candidate_labels,
    full_scores,
    previous_positions,
)


def time_major_pairs(
    params: ModelParams,
    pos: Array,
    present: Array,
    goal_pos: Array,
    alive: Array,
    followers: Array,
) -> PairInputs:
    """Pair features, time-major: x_pp (S, B, Nf, A - 1, F), x_pe (S, B, Nf, M, F)."""
    cfg = params.config
    pos_t = jnp.swapaxes(pos, 0, 1)
    pres_t = jnp.swapaxes(present, 0, 1)
    prev = previous_positions(pos_t, pres_t)
    return build_pairs(
        cfg.features,
        cfg.downsample,
        pos_t,
        prev,
        pres_t,
        goal_pos,
        jnp.swapaxes(alive, 0, 1),
        followers,
    )


@eqx.filter_jit
def sequence_scores(
    params: ModelParams,
    pos: Array,
    present: Array,
    goal_pos: Array,
    alive: Array,
) -> Array:
    """Leadership scores w[b, s, i, c] of every follower at every observation.

    Inputs are down-sampled observations (see `lfg.model.preprocess`), positions NaN-free.
    Rows sum to one over valid candidates; w[..., i, i] = 0; absent agents and captured
    goals get exactly 0.
    """
    n_b, _, n_a, _ = pos.shape
    followers = jnp.broadcast_to(jnp.arange(n_a), (n_b, n_a))
    pairs = time_major_pairs(params, pos, present, goal_pos, alive, followers)
    w = masked_softmax(sequence_logits(params, pairs)[0], candidate_mask(pairs))
    return jnp.swapaxes(full_scores(w, n_a, goal_pos.shape[1]), 0, 1)


@eqx.filter_jit
def _eval_chunk(params: ModelParams, pos, present, goal_pos, alive, label):
    """Per-(game, observation, follower) correctness and loss of one chunk of games."""
    n_b, _, n_a, _ = pos.shape
    n_m = goal_pos.shape[1]
    followers = jnp.broadcast_to(jnp.arange(n_a), (n_b, n_a))
    pairs = time_major_pairs(params, pos, present, goal_pos, alive, followers)
    logits, _ = sequence_logits(params, pairs)
    mask = candidate_mask(pairs)
    lab = candidate_labels(jnp.swapaxes(label, 0, 1), followers, n_a, n_m)
    ok, nll = example_terms(logits, mask, lab, jnp.swapaxes(present, 0, 1))
    pred = jnp.argmax(jnp.where(mask, logits, -jnp.inf), -1)
    correct = (pred == lab) & ok
    return jnp.swapaxes(ok, 0, 1), jnp.swapaxes(correct, 0, 1), jnp.swapaxes(nll, 0, 1)


def example_terms(logits: Array, mask: Array, lab: Array, follower_present: Array):
    """Which (obs, game, follower) entries are labelled examples, and their NLL.

    An example needs a known label whose candidate is valid and a present follower.
    """
    safe = jnp.maximum(lab, 0)
    lab_ok = (lab >= 0) & jnp.take_along_axis(mask, safe[..., None], -1)[..., 0]
    ok = lab_ok & follower_present
    logp = masked_log_softmax(logits, mask)
    nll = -jnp.take_along_axis(logp, safe[..., None], -1)[..., 0]
    return ok, jnp.where(ok, nll, 0.0)


def evaluate(params: ModelParams, data: Sampled, chunk: int = 256) -> dict[str, float]:
    """Validation metrics on down-sampled games.

    Returns:
        acc: fraction of labelled (game, observation, follower) examples whose argmax
            candidate is the label (the paper's validation accuracy).
        acc_last: the same at each game's last observation only (whole-game evidence).
        loss: mean cross-entropy over the labelled examples.
        n: number of labelled examples.
    """
    n_ok = n_correct = 0
    nll_sum = 0.0
    last_ok = last_correct = 0
    chunk = fit_chunk(data, chunk, params.config.hidden)
    for lo, hi, sl in _chunks(data.n_games, chunk):
        ok, correct, nll = _eval_chunk(params, *_padded(data, lo, hi, chunk, labels=True))
        ok, correct, nll = (np.asarray(x)[: hi - lo] for x in (ok, correct, nll))
        n_ok += int(ok.sum())
        n_correct += int(correct.sum())
        nll_sum += float(nll.sum())
        last = np.maximum(data.n_obs[sl] - 1, 0)
        g = np.arange(hi - lo)
        last_ok += int(ok[g, last].sum())
        last_correct += int(correct[g, last].sum())
    return {
        "acc": n_correct / max(n_ok, 1),
        "acc_last": last_correct / max(last_ok, 1),
        "loss": nll_sum / max(n_ok, 1),
        "n": n_ok,
    }


# Bytes a chunk of games may take inside the jitted pass. The input projections of every
# pair at every observation are materialised at once (S x A x (A - 1 + M) x 4H floats a
# game), so games with many agents are scored in fewer-game chunks: a 30-agent flock of
# 350 observations took ~0.8 GB a game (measured peak memory). Small games (the paper's)
# keep the full chunk.
CHUNK_BYTES = 2 * 2**30


def fit_chunk(data: Sampled, chunk: int, hidden: int) -> int:
    """`chunk`, or fewer games when `chunk` games would take more than `CHUNK_BYTES`."""
    a = data.n_agents
    pairs = a * max(a - 1 + data.goal_pos.shape[1], 1)
    per_game = data.pos.shape[1] * pairs * (10 * hidden + 32) * 4
    return max(1, min(chunk, CHUNK_BYTES // max(per_game, 1)))


def _chunks(n: int, chunk: int):
    for lo in range(0, n, chunk):
        hi = min(lo + chunk, n)
        yield lo, hi, slice(lo, hi)


def _pad(x: np.ndarray, size: int, fill) -> np.ndarray:
    """Pad the leading axis to `size` (fixed chunk shapes: one compilation)."""
    if x.shape[0] == size:
        return x
    pad = np.full((size - x.shape[0],) + x.shape[1:], fill, x.dtype)
    return np.concatenate([x, pad])


def _padded(data: Sampled, lo: int, hi: int, chunk: int, labels: bool = False):
    """Games lo:hi padded to the chunk size (or all games, if fewer than a chunk)."""
    size = min(chunk, data.n_games)
    out = (
        _pad(data.pos[lo:hi], size, 0.0),
        _pad(data.present[lo:hi], size, False),
        _pad(data.goal_pos[lo:hi], size, 0.0),
        _pad(data.alive[lo:hi], size, False),
    )
    return out + (_pad(data.label[lo:hi], size, -1),) if labels else out


def scores_sampled(params: ModelParams, data: Sampled, chunk: int = 256) -> np.ndarray:
    """(G, S, A, A + M) scores of down-sampled games, in fixed-size chunks of games."""
    out = []
    chunk = fit_chunk(data, chunk, params.config.hidden)
    for lo, hi, _ in _chunks(data.n_games, chunk):
        w = sequence_scores(params, *_padded(data, lo, hi, chunk))
        out.append(np.asarray(w)[: hi - lo])
    return np.concatenate(out)
