"""Down-sampling, pair construction, labels and feature standardisation.

Sequences: a game is observed every `downsample` raw steps, at raw times 0, k, 2k, ...
(k = downsample). The model is a whole-history LSTM over that down-sampled stream: it
starts from a zero state at the game's first observation and never resets, so streaming
inference (one observation at a time, `lfg.model.streaming`) is exactly the same
computation as the whole-sequence pass used in training.

Candidate layout: for follower i the model scores C = (A - 1) + M candidates, the other
agents in increasing index order (`others(A)[i]`) then the goals. `full_scores` maps
that layout to the package-wide (A, A + M) column layout with w[i, i] = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax import Array

from lfg.data.dataset import UNKNOWN_LEADER, Dataset
from lfg.errors import check_int
from lfg.model.features import feature_width, pair_features

# A standard deviation below this means a constant column (e.g. a goal's velocity): it is
# centred and left unscaled instead of blowing up.
_STD_FLOOR = 1e-6


@dataclass(frozen=True)
class Sampled:
    """A dataset down-sampled to model observations (NumPy, games first).

    Attributes (G games, S = ceil(T / k) observations, A agents, M goals):
        pos: (G, S, A, 2) float32 agent positions; 0 where the agent is absent.
        present: (G, S, A) bool, agent present and observation inside the game.
        alive: (G, S, M) bool, goal alive and observation inside the game.
        goal_pos: (G, M, 2) float32.
        label: (G, S, A) int16 ground-truth leader column, -1 unknown or past the end.
        n_obs: (G,) int32 observations inside each game.
        downsample: k.
    """

    pos: np.ndarray
    present: np.ndarray
    alive: np.ndarray
    goal_pos: np.ndarray
    label: np.ndarray
    n_obs: np.ndarray
    downsample: int

    @property
    def n_games(self) -> int:
        return int(self.pos.shape[0])

    @property
    def n_agents(self) -> int:
        return int(self.pos.shape[2])

    @property
    def n_goals(self) -> int:
        return int(self.goal_pos.shape[1])

    def select(self, games: np.ndarray) -> Sampled:
        return Sampled(
            self.pos[games],
            self.present[games],
            self.alive[games],
            self.goal_pos[games],
            self.label[games],
            self.n_obs[games],
            self.downsample,
        )


def sample_times(n_steps: int, downsample: int) -> np.ndarray:
    """Raw timesteps that are model observations: 0, k, 2k, ... < n_steps."""
    return np.arange(0, n_steps, downsample)


def downsample_dataset(ds: Dataset, downsample: int) -> Sampled:
    """Keep every `downsample`-th timestep of every game (see module docstring)."""
    check_int(downsample, "downsample")
    ds.validate()
    idx = sample_times(ds.n_steps, downsample)
    inside = idx[None, :] < ds.length[:, None]
    present = ds.agent_present[:, idx] & inside[:, :, None]
    pos = np.where(present[..., None], ds.agent_pos[:, idx], 0.0).astype(np.float32)
    label = np.where(inside[:, :, None], ds.leader[:, idx], UNKNOWN_LEADER).astype(np.int16)
    return Sampled(
        pos=pos,
        present=present,
        alive=ds.goal_alive[:, idx] & inside[:, :, None],
        goal_pos=np.asarray(ds.goal_pos, np.float32),
        label=label,
        n_obs=inside.sum(1).astype(np.int32),
        downsample=downsample,
    )


@lru_cache(maxsize=64)
def others(n_agents: int) -> np.ndarray:
    """(A, A - 1) int32: for follower i, the other agents in increasing order."""
    a = np.arange(n_agents)
    return np.stack([a[a != i] for i in range(n_agents)]).reshape(n_agents, n_agents - 1)


@lru_cache(maxsize=64)
def full_to_candidate(n_agents: int, n_goals: int) -> np.ndarray:
    """(A, A + M) int32: candidate index of full column c for follower i (-1 if c == i)."""
    a, m = n_agents, n_goals
    out = np.empty((a, a + m), np.int32)
    for i in range(a):
        for c in range(a + m):
            out[i, c] = -1 if c == i else (c - (c > i) if c < a else c - 1)
    return out


def candidate_labels(label: Array, followers: Array, n_agents: int, n_goals: int) -> Array:
    """Map full leader columns to candidate indices (-1 for unknown or self)."""
    table = jnp.asarray(full_to_candidate(n_agents, n_goals))
    lab = jnp.asarray(label).astype(jnp.int32)
    ok = lab >= 0
    mapped = table[followers, jnp.clip(lab, 0, n_agents + n_goals - 1)]
    return jnp.where(ok, mapped, -1)


def full_scores(w_cand: Array, n_agents: int, n_goals: int) -> Array:
    """Candidate-layout scores (C = A - 1 + M) to full columns (A + M); w[i, i] = 0."""
    inv = jnp.asarray(full_to_candidate(n_agents, n_goals))
    gathered = jnp.take_along_axis(
        w_cand, jnp.broadcast_to(jnp.maximum(inv, 0), w_cand.shape[:-1] + inv.shape[-1:]), -1
    )
    return jnp.where(inv >= 0, gathered, 0.0)


class PairInputs(eqx.Module):
    """Raw (unnormalised) features and masks of every (follower, candidate) pair.

    Attributes (leading axes `...` are e.g. (S, B) time-major; Nf followers per game):
        x_pp: (..., Nf, A - 1, F) player-player features. m_pp: (..., Nf, A - 1) bool.
        x_pe: (..., Nf, M, F) player-evader features. m_pe: (..., Nf, M) bool.
    """

    x_pp: Array
    m_pp: Array
    x_pe: Array
    m_pe: Array


def previous_positions(pos: Array, present: Array) -> Array:
    """Position at the previous observation, or the current one where there is none.

    Time-major. An agent that was absent at s - 1 (or s = 0) gets zero velocity at s.
    """
    prev = jnp.concatenate([pos[:1], pos[:-1]], axis=0)
    prev_ok = jnp.concatenate([jnp.zeros_like(present[:1]), present[:-1]], axis=0)
    return jnp.where(prev_ok[..., None], prev, pos)


def build_pairs(
    names: tuple[str, ...],
    downsample: int,
    pos: Array,
    prev: Array,
    present: Array,
    goal_pos: Array,
    alive: Array,
    followers: Array,
) -> PairInputs:
    """Features and masks for followers `followers` against all their candidates.

    `*L` is any number of leading (time) axes, shared by all per-observation inputs: the
    whole-sequence pass uses (S,), streaming uses none. Positions must be NaN-free.
    """
    n_agents = pos.shape[-2]
    b_idx = jnp.arange(pos.shape[-3])[:, None]
    f_pos = pos[..., b_idx, followers, :]  # (*L, B, Nf, 2)
    f_prev = prev[..., b_idx, followers, :]
    cand = jnp.asarray(others(n_agents))[followers]  # (B, Nf, A-1)
    bb = b_idx[:, :, None]
    c_pos = pos[..., bb, cand, :]  # (*L, B, Nf, A-1, 2)
    c_prev = prev[..., bb, cand, :]
    x_pp = pair_features(
        names, f_pos[..., None, :], f_prev[..., None, :], c_pos, c_prev, downsample
    )
    m_pp = present[..., bb, cand]
    g = goal_pos[:, None, :, :]  # (B, 1, M, 2): goals do not move
    x_pe = pair_features(names, f_pos[..., None, :], f_prev[..., None, :], g, g, downsample)
    m_pe = jnp.broadcast_to(alive[..., :, None, :], x_pe.shape[:-1])
    return PairInputs(x_pp, m_pp, x_pe, m_pe)


class Normaliser(eqx.Module):
    """Per-feature standardisation, fitted on training data (P-P and P-E separately).

    Attributes: mean_pp, std_pp, mean_pe, std_pe: (F,) float32.
    """

    mean_pp: Array
    std_pp: Array
    mean_pe: Array
    std_pe: Array

    @staticmethod
    def identity(n_features: int) -> Normaliser:
        z, o = jnp.zeros(n_features), jnp.ones(n_features)
        return Normaliser(z, o, z, o)

    def apply(self, p: PairInputs) -> tuple[Array, Array]:
        """Standardised (x_pp, x_pe); masked pairs keep their (finite) values."""
        return (p.x_pp - self.mean_pp) / self.std_pp, (p.x_pe - self.mean_pe) / self.std_pe

    def to_dict(self) -> dict[str, list[float]]:
        return {k: np.asarray(getattr(self, k)).tolist() for k in _NORM_KEYS}

    @staticmethod
    def from_dict(d: dict, n_features: int) -> Normaliser:
        arrs = []
        for k in _NORM_KEYS:
            a = np.asarray(d[k], np.float32)
            if a.shape != (n_features,) or not np.isfinite(a).all():
                raise ValueError(f"statistic {k} has shape {a.shape} or non-finite values")
            arrs.append(jnp.asarray(a))
        return Normaliser(*arrs)


_NORM_KEYS = ("mean_pp", "std_pp", "mean_pe", "std_pe")


@eqx.filter_jit
def _moments(names, downsample, pos, present, goal_pos, alive):
    """Masked sums (count, sum, sum of squares) of P-P and P-E features of a chunk."""
    pos_t = jnp.swapaxes(pos, 0, 1)
    pres_t = jnp.swapaxes(present, 0, 1)
    prev = previous_positions(pos_t, pres_t)
    n_b, n_a = pos.shape[0], pos.shape[2]
    followers = jnp.broadcast_to(jnp.arange(n_a), (n_b, n_a))
    p = build_pairs(
        names, downsample, pos_t, prev, pres_t, goal_pos, jnp.swapaxes(alive, 0, 1), followers
    )
    f_ok = pres_t[..., None]  # the follower must be present too

    def sums(x, m):
        w = (m & f_ok).astype(jnp.float32)[..., None]
        x = x.reshape(-1, x.shape[-1])
        w = w.reshape(-1, 1)
        return w.sum(), (w * x).sum(0), (w * x * x).sum(0)

    return sums(p.x_pp, p.m_pp), sums(p.x_pe, p.m_pe)


def fit_normaliser(data: list[Sampled], names: tuple[str, ...], chunk: int = 256) -> Normaliser:
    """Mean and standard deviation of every feature over the given (training) data.

    Statistics pool all present (follower, candidate) pairs at all in-game observations
    of all datasets, accumulated in float64 chunk by chunk (bounded memory).
    """
    n_f = feature_width(names)
    acc = {k: [0.0, np.zeros(n_f), np.zeros(n_f)] for k in ("pp", "pe")}
    for d in data:
        k = d.downsample
        for lo in range(0, d.n_games, chunk):
            sl = slice(lo, lo + chunk)
            pp, pe = _moments(names, k, d.pos[sl], d.present[sl], d.goal_pos[sl], d.alive[sl])
            for key, s in (("pp", pp), ("pe", pe)):
                for j in range(3):
                    acc[key][j] = acc[key][j] + np.asarray(s[j], np.float64)
    out = []
    for key in ("pp", "pe"):
        n, s1, s2 = acc[key]
        if n == 0:  # e.g. one-agent data has no P-P pairs: leave that module unscaled
            out += [np.zeros(n_f), np.ones(n_f)]
            continue
        mean = s1 / n
        std = np.sqrt(np.maximum(s2 / n - mean * mean, 0.0))
        out += [mean, np.where(std < _STD_FLOOR, 1.0, std)]
    return Normaliser(*(jnp.asarray(a, jnp.float32) for a in out))
