"""The pairwise leadership network (paper Sec. III-A, Fig. 4).

Two layer-norm LSTM submodules with their own weights: P-P scores "agent j leads
follower i" and P-E scores "goal g leads follower i". Each runs once per (follower,
candidate) pair over that pair's feature sequence and emits one logit per observation;
a softmax over all of i's candidates (other agents, then goals) gives the leadership
scores. The same weights serve any number of agents and goals because every pair is an
independent row of one big LSTM batch; with no goals (M = 0) the P-E submodule has no
rows and the softmax runs over the other agents only.

Layout: time-major. A whole-sequence pass flattens every (game, follower, candidate)
pair of a batch into the row axis of one scan, P-P and P-E side by side in the same loop
body, so the CPU sees a few large kernels per step instead of many small ones.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array

from lfg.errors import LfgError, check_int
from lfg.model.features import DEFAULT_FEATURES, feature_width, validate_features
from lfg.model.lstm import LNLSTMCell
from lfg.model.preprocess import Normaliser, PairInputs

_NEG = -1e30
# Sequences up to this many observations are fully unrolled in `sequence_logits`.
MAX_UNROLL = 8


@dataclass(frozen=True)
class ModelConfig:
    """What fixes the model's shape and input transform (stored in every checkpoint).

    Attributes:
        hidden: LSTM hidden size (paper: 64).
        features: names of the per-observation pair features (`lfg.model.features`).
        downsample: raw game steps between model observations.
    """

    hidden: int = 64
    features: tuple[str, ...] = DEFAULT_FEATURES
    downsample: int = 10

    def __post_init__(self) -> None:
        object.__setattr__(self, "features", validate_features(self.features))
        for name in ("hidden", "downsample"):
            object.__setattr__(self, name, check_int(getattr(self, name), name))

    @property
    def n_features(self) -> int:
        return feature_width(self.features)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["features"] = list(self.features)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ModelConfig:
        known = set(cls.__dataclass_fields__)
        if not isinstance(d, dict) or set(d) - known:
            raise LfgError("model_config", f"expected keys {sorted(known)}, got {d!r}")
        d = dict(d)
        if "features" in d:
            d["features"] = tuple(d["features"])
        return cls(**d)


class PairwiseNet(eqx.Module):
    """Trainable weights: the P-P and P-E LSTMs and their linear logit heads.

    Attributes (H hidden): pp, pe: LNLSTMCell; head_pp, head_pe: (H,); bias: (2,) the
    P-P and P-E logit offsets (a learned prior between "follows an agent" and "a goal").
    """

    pp: LNLSTMCell
    pe: LNLSTMCell
    head_pp: Array
    head_pe: Array
    bias: Array

    def __init__(self, config: ModelConfig, *, key: jax.Array) -> None:
        k_pp, k_pe = jax.random.split(key)
        self.pp = LNLSTMCell(config.n_features, config.hidden, key=k_pp)
        self.pe = LNLSTMCell(config.n_features, config.hidden, key=k_pe)
        # Zero heads: the untrained model gives uniform scores, a neutral start.
        self.head_pp = jnp.zeros(config.hidden)
        self.head_pe = jnp.zeros(config.hidden)
        self.bias = jnp.zeros(2)


class ModelParams(eqx.Module):
    """Everything inference needs, as one pytree: weights, input statistics, config."""

    net: PairwiseNet
    norm: Normaliser
    config: ModelConfig = eqx.field(static=True)


def init_params(config: ModelConfig, key: jax.Array, norm: Normaliser | None = None) -> ModelParams:
    """Fresh weights from `key` (identity normalisation unless `norm` is given)."""
    norm = Normaliser.identity(config.n_features) if norm is None else norm
    return ModelParams(PairwiseNet(config, key=key), norm, config)


class LSTMState(eqx.Module):
    """Recurrent state of every pair (streaming). Shapes: (*B, C1, H) and (*B, C2, H)."""

    h_pp: Array
    c_pp: Array
    h_pe: Array
    c_pe: Array


def zero_lstm_state(batch: tuple[int, ...], n_pp: int, n_pe: int, hidden: int) -> LSTMState:
    z1 = jnp.zeros((*batch, n_pp, hidden), jnp.float32)
    z2 = jnp.zeros((*batch, n_pe, hidden), jnp.float32)
    return LSTMState(z1, z1, z2, z2)


def _logits(net: PairwiseNet, h_pp: Array, h_pe: Array) -> tuple[Array, Array]:
    return h_pp @ net.head_pp + net.bias[0], h_pe @ net.head_pe + net.bias[1]


def sequence_logits(
    params: ModelParams, pairs: PairInputs, init: LSTMState | None = None
) -> tuple[Array, LSTMState]:
    """Logits of every pair at every observation, and the final recurrent state.

    Args:
        pairs: time-major features, x_pp (S, *B, C1, F), x_pe (S, *B, C2, F).
        init: the state before the first observation, shaped (*B, C1, H) / (*B, C2, H);
            None is the zero state of a game's start.
    Returns logits (S, *B, C1 + C2) (agents' candidates first, then goals) and the
    state after the last observation.
    """
    net = params.net
    x_pp, x_pe = params.norm.apply(pairs)
    s, f = x_pp.shape[0], x_pp.shape[-1]
    n1, n2 = x_pp.shape[1:-1], x_pe.shape[1:-1]
    has_pp = x_pp.shape[-2] > 0  # one-agent games have no P-P pairs
    has_pe = x_pe.shape[-2] > 0  # goal-less data (animals, crowds) has no P-E pairs
    hd = net.pp.hidden
    if init is None:
        init = zero_lstm_state(x_pe.shape[1:-2], x_pp.shape[-2], x_pe.shape[-2], hd)
    # Input halves of the gates for all observations at once: one big matmul each.
    xp_pp = net.pp.project_inputs(x_pp.reshape(s, -1, f))
    xp_pe = net.pe.project_inputs(x_pe.reshape(s, -1, f))

    def body(carry, xs):
        h1, c1, h2, c2 = carry
        a, b = xs
        if has_pp:
            h1, c1 = net.pp.step(a, h1, c1)
        if has_pe:
            h2, c2 = net.pe.step(b, h2, c2)
        return (h1, c1, h2, c2), (h1, h2)

    flat = tuple(x.reshape(-1, hd) for x in (init.h_pp, init.c_pp, init.h_pe, init.c_pe))
    # XLA:CPU runs a rolled scan's backward pass far slower than straight-line code;
    # short sequences (truncated-BPTT chunks) are unrolled completely (docs/model.md).
    unroll = s if 0 < s <= MAX_UNROLL else 1
    (h1, c1, h2, c2), (hs_pp, hs_pe) = jax.lax.scan(body, flat, (xp_pp, xp_pe), unroll=unroll)
    final = LSTMState(
        h1.reshape(*n1, hd), c1.reshape(*n1, hd), h2.reshape(*n2, hd), c2.reshape(*n2, hd)
    )
    l_pp, l_pe = _logits(net, hs_pp, hs_pe)
    logits = jnp.concatenate([l_pp.reshape(s, *n1), l_pe.reshape(s, *n2)], -1)
    return logits, final


def step_logits(
    params: ModelParams, state: LSTMState, pairs: PairInputs
) -> tuple[LSTMState, Array]:
    """Advance every pair one observation (features x_pp (*B, C1, F), x_pe (*B, C2, F))."""
    net = params.net
    x_pp, x_pe = params.norm.apply(pairs)
    hd = net.pp.hidden
    n1, n2 = x_pp.shape[:-1], x_pe.shape[:-1]
    h1, c1 = state.h_pp.reshape(-1, hd), state.c_pp.reshape(-1, hd)
    if x_pp.shape[-2] > 0:
        h1, c1 = net.pp.step(net.pp.project_inputs(x_pp.reshape(-1, x_pp.shape[-1])), h1, c1)
    h2, c2 = state.h_pe.reshape(-1, hd), state.c_pe.reshape(-1, hd)
    if x_pe.shape[-2] > 0:  # M = 0: no P-E pairs to advance
        h2, c2 = net.pe.step(net.pe.project_inputs(x_pe.reshape(-1, x_pe.shape[-1])), h2, c2)
    new = LSTMState(
        h1.reshape(*n1, hd), c1.reshape(*n1, hd), h2.reshape(*n2, hd), c2.reshape(*n2, hd)
    )
    l_pp, l_pe = _logits(net, new.h_pp, new.h_pe)
    return new, jnp.concatenate([l_pp, l_pe], -1)


def candidate_mask(pairs: PairInputs) -> Array:
    return jnp.concatenate([pairs.m_pp, pairs.m_pe], -1)


def masked_softmax(logits: Array, mask: Array) -> Array:
    """Softmax over the last axis restricted to `mask`; masked entries are exactly 0.

    A row with no valid candidate is all zeros (it cannot sum to one).
    """
    if logits.shape[-1] == 0:  # a lone agent and no goals: no candidates at all
        return jnp.zeros(logits.shape, jnp.float32)
    lg = jnp.where(mask, logits, _NEG)
    e = jnp.exp(lg - lg.max(-1, keepdims=True)) * mask
    return e / jnp.maximum(e.sum(-1, keepdims=True), 1e-30)


def masked_log_softmax(logits: Array, mask: Array) -> Array:
    """log of `masked_softmax` on valid entries (masked entries: a large negative)."""
    if logits.shape[-1] == 0:
        return jnp.zeros(logits.shape, jnp.float32)
    lg = jnp.where(mask, logits, _NEG)
    return lg - jax.nn.logsumexp(lg, axis=-1, keepdims=True)
