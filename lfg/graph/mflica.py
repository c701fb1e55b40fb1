"""mFLICA, a peer method for leadership inference (Amornbunchornvej & Berger-Wolf, SDM 2018).

mFLICA ("multiple-faction leadership inference from coordinated activities") infers, in
sliding time windows, a *following network* from time-lagged similarity of the agents'
time series, then *factions* by reachability: an *initiator* (faction leader) is an agent
that follows nobody, its faction every agent with a directed path to it. The reading of
the method and every choice made here are in docs/evaluation.md ("mFLICA").

Pipeline (all steps causal: the network at step t uses steps <= t only):

1. Series: each agent's position (`series="position"`, default: the SDM code's raw
   coordinates) or unit step direction (`series="heading"`).
2. Windows end at e = 0, shift, 2 * shift, ...; window e holds steps (e - window, e].
   A pair (i, j) is compared in window e when both are present at e; it uses the steps
   since both (re)entered, and only when there are at least `min_overlap` of them.
3. Following relation (mFLICA's `followingRelation`): the DTW alignment of i's series
   (follower candidate) to j's under a Sakoe-Chiba band of half width `max_lag`;
   f_ij = mean over the optimal warping path of sign(index_i - index_j), in [-1, 1]. f > 0:
   i's pattern appears in j's series earlier, so i follows j with degree f; f < 0: j
   follows i with degree -f. Edge i -> j when the degree is >= `sigma`.
4. The network of window e holds for steps e .. e + shift - 1.
5. Factions (mFLICA's `getFactions`): initiators are the present agents without an
   outgoing edge among the agents present at t; a follower's faction leader (its *root*)
   is the initiator it reaches, the one with the largest faction when it reaches several.

`mflica_scores` turns the network into leadership scores obeying the scores contract of
`lfg.graph.baselines` (see its docstring for the tiers); `mflica_factions` returns
mFLICA's own roots and initiators. `follow_values` is the jitted DTW core, vectorised
over a batch of (game, window, pair) triples.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from lfg.data.compact import column_invariant
from lfg.data.dataset import Dataset
from lfg.errors import LfgError, check_int
from lfg.graph.baselines import (
    _check_ds,
    _finish,
    _run,
    _unit_velocity,
    heading_terms,
)

__all__ = [
    "FollowingNetwork",
    "MflicaSettings",
    "factions",
    "follow_values",
    "following_network",
    "mflica_factions",
    "mflica_scores",
    "network_at",
]

SERIES = ("heading", "position")

# (game, window, pair) triples per DTW call; the last block is padded, so one shape
# compiles per (window, max_lag, series dimension).
_BLOCK = 4096


@dataclass(frozen=True)
class MflicaSettings:
    """mFLICA parameters (steps are simulation steps; ~1 unit walked per step).

    Attributes:
        window: steps per sliding window (omega). mFLICA's default is 10 % of the series
            length: 100 = 10 % of the simulator's 1000-step game limit.
        shift: steps between two window ends (delta); mFLICA: 10 % of the window.
        max_lag: half width of the DTW band, the largest time delay (mFLICA's
            `lagWindow`: 10 % of the window).
        sigma: following threshold on the degree |f| (mFLICA's default 0.5).
        series: "position" (raw coordinates, as mFLICA's SDM code) or "heading" (unit
            step directions).
        min_overlap: fewest steps two agents must share in a window to be compared
            (> max_lag; below 2 * max_lag the band spans most of the overlap).
        sharpness: softmax weight of the score tiers in `mflica_scores` (> 0).
        goal_window, goal_dist_scale: the heading baseline's `window` and `dist_scale`,
            used for the goal columns (an initiator follows the goal it walks towards).
    """

    window: int = 100
    shift: int = 10
    max_lag: int = 10
    sigma: float = 0.5
    series: str = "position"
    min_overlap: int = 20
    sharpness: float = 4.0
    goal_window: int = 10
    goal_dist_scale: float = 100.0

    def __post_init__(self) -> None:
        for name in ("window", "shift", "max_lag", "min_overlap", "goal_window"):
            object.__setattr__(self, name, check_int(getattr(self, name), name))
        if self.min_overlap <= self.max_lag or self.min_overlap > self.window:
            raise LfgError(
                "min_overlap",
                f"must be in (max_lag, window] = ({self.max_lag}, {self.window}], "
                f"got {self.min_overlap}",
            )
        if isinstance(self.sigma, bool) or not isinstance(self.sigma, (int, float)):
            raise LfgError("sigma", f"must be a number in (0, 1], got {self.sigma!r}")
        if not 0 < self.sigma <= 1:
            raise LfgError("sigma", f"must be in (0, 1], got {self.sigma!r}")
        if self.series not in SERIES:
            raise LfgError("series", f"unknown series {self.series!r}; allowed: {SERIES}")
        for name in ("sharpness", "goal_dist_scale"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise LfgError(name, f"must be a number > 0, got {v!r}")


# ------------------------------------------------------------------------ DTW core


@partial(jax.jit, static_argnames=("max_lag",))
def follow_values(y: jax.Array, x: jax.Array, start: jax.Array, max_lag: int) -> jax.Array:
    """mFLICA's following relation of y to x for a batch of series pairs.

    DTW of y (rows i) against x (columns j) on steps [start, W), local cost |y_i - x_j|
    (Euclidean), steps (i-1, j-1), (i-1, j), (i, j-1) (ties in that order), band
    |i - j| <= max_lag. The value is the mean of sign(i - j) over the cells of the
    optimal path from (start, start) to (W-1, W-1); > 0: y follows x.

    The path's sums are carried forward with the cost (no backtracking), so memory is
    O(B * max_lag).

    Args:
        y, x: (B, W, d) float32 series.
        start: (B,) int first step used (W - 1: a single cell, value 0).
        max_lag: band half width (static).

    Returns:
        (B,) float32 in [-1, 1].
    """
    b, w, _ = y.shape
    lag = max_lag
    band = 2 * lag + 1
    inf = jnp.float32(jnp.inf)
    off = np.arange(-lag, lag + 1)  # k = j - i
    sgn = -np.sign(off).astype(np.float32)  # sign(i - j)
    # Band-major layout (band, B): each cell of the band scan reads a contiguous row.
    xp = jnp.pad(jnp.swapaxes(x, 0, 1), ((lag, lag), (0, 0), (0, 0)))  # (W + 2 lag, B, d)
    start = start.astype(jnp.int32)[None, :]

    def row(carry, inp):
        d_prev, s_prev, n_prev = carry  # (band, B) over k
        i, yi = inp  # yi (B, d)
        xs = jax.lax.dynamic_slice_in_dim(xp, i, band, axis=0)  # x_j, j = i + k
        c = jnp.sqrt(((yi[None] - xs) ** 2).sum(axis=-1))  # (band, B)
        j = i + off[:, None]
        ok = (j >= start) & (j < w) & (i >= start)
        first = (i == start) & (off[:, None] == 0)
        # Diagonal predecessor (i-1, j-1) has offset k, vertical (i-1, j) offset k + 1.
        pad = jnp.full((1, b), inf)
        zero = jnp.zeros((1, b))
        d_v = jnp.concatenate([d_prev[1:], pad])
        take_v = d_v < d_prev
        d_a = jnp.where(first, 0.0, jnp.where(take_v, d_v, d_prev))
        s_a = jnp.where(first, 0.0, jnp.where(take_v, jnp.concatenate([s_prev[1:], zero]), s_prev))
        n_a = jnp.where(first, 0.0, jnp.where(take_v, jnp.concatenate([n_prev[1:], zero]), n_prev))
        # Horizontal predecessor (i, j-1) lies in this row: a scan over the band.
        ds, ss, ns = [], [], []
        for k in range(band):
            dk, sk, nk = d_a[k], s_a[k], n_a[k]
            if k:
                take_h = ds[-1] < dk
                dk = jnp.where(take_h, ds[-1], dk)
                sk = jnp.where(take_h, ss[-1], sk)
                nk = jnp.where(take_h, ns[-1], nk)
            okk = ok[k]
            ds.append(jnp.where(okk, dk + c[k], inf))
            ss.append(jnp.where(okk, sk + sgn[k], 0.0))
            ns.append(jnp.where(okk, nk + 1.0, 0.0))
        return (jnp.stack(ds), jnp.stack(ss), jnp.stack(ns)), None

    init = (jnp.full((band, b), inf), jnp.zeros((band, b)), jnp.zeros((band, b)))
    steps = (jnp.arange(w), jnp.swapaxes(y, 0, 1))
    (_, s_end, n_end), _ = jax.lax.scan(row, init, steps)
    return s_end[lag] / jnp.maximum(n_end[lag], 1.0)


# ----------------------------------------------------------------- following network


@dataclass(frozen=True)
class FollowingNetwork:
    """mFLICA's weighted following networks, one per window.

    Attributes:
        follow: (G, K, A, A) float32, follow[g, k, i, j] = degree in (0, 1] to which i
            follows j in window k (0: not compared or j follows i).
        window_end: (K,) int, the last step of each window (k * shift).
        shift: steps between window ends; the network of window k holds for steps
            window_end[k] .. window_end[k] + shift - 1.
        sigma: the edge threshold.
    """

    follow: np.ndarray
    window_end: np.ndarray
    shift: int
    sigma: float

    def at(self, g: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(N,) games and steps -> (N, A, A) weighted networks in force at those steps."""
        return self.follow[g, np.asarray(t) // self.shift]


def _run_start(present: np.ndarray) -> np.ndarray:
    """(g, T, A) bool -> (g, T, A) int, first step of the presence run containing t."""
    t = present.shape[1]
    steps = np.arange(t)[None, :, None]
    prev = np.concatenate([np.zeros_like(present[:, :1]), present[:, :-1]], axis=1)
    return np.maximum.accumulate(np.where(present & ~prev, steps, 0), axis=1)


def _series(ds: Dataset, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(G, T, A, 2) series and (G, T, A) first step of it usable at t (its run start)."""
    present = ds.agent_present.astype(bool) & ds.valid[:, :, None]
    rs = _run_start(present)
    if kind == "position":
        return ds.agent_pos.astype(np.float32), rs
    v = np.asarray(_unit_velocity(jnp.asarray(ds.agent_pos, jnp.float32), jnp.asarray(present)))
    # A step direction needs the previous step too: it starts one step into the run.
    return v, rs + 1


# Recent networks by content, so that a dataset's scores and its factions (which evaluation
# asks for one after the other, on equal but distinct chunk copies) share one DTW pass.
_CACHE: OrderedDict[tuple[str, MflicaSettings | None], FollowingNetwork] = OrderedDict()
_CACHE_SIZE = 16


def _cached_network(ds: Dataset, settings: MflicaSettings | None) -> FollowingNetwork:
    h = hashlib.sha1()
    for arr in (ds.agent_pos, ds.agent_present, ds.length):
        h.update(np.ascontiguousarray(arr).tobytes())
        h.update(repr(arr.shape).encode())
    key = (h.hexdigest(), MflicaSettings() if settings is None else settings)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    net = following_network(ds, settings)
    _CACHE[key] = net
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return net


def following_network(ds: Dataset, settings: MflicaSettings | None = None) -> FollowingNetwork:
    """mFLICA's following network of every window of every game (module docstring 1-4).

    Returns:
        `FollowingNetwork` with follow (G, K, A, A), K = ceil(T / shift).
    """
    _check_ds(ds)
    s = MflicaSettings() if settings is None else settings
    if not isinstance(s, MflicaSettings):
        raise LfgError("settings", f"expected MflicaSettings, got {type(s).__name__}")
    g_n, t_n, a = ds.n_games, ds.n_steps, ds.n_agents
    ends = np.arange(0, t_n, s.shift)
    follow = np.zeros((g_n, len(ends), a, a), np.float32)
    if a < 2:
        return FollowingNetwork(follow, ends, s.shift, float(s.sigma))
    series, first = _series(ds, s.series)
    present = ds.agent_present.astype(bool) & ds.valid[:, :, None]
    iu, ju = np.triu_indices(a, 1)
    pres_e = present[:, ends]  # (G, K, A)
    first_e = first[:, ends]
    s0 = np.maximum(
        np.maximum(ends[None, :, None] - s.window + 1, first_e[..., iu]), first_e[..., ju]
    )
    n_common = ends[None, :, None] - s0 + 1  # (G, K, P)
    keep = pres_e[..., iu] & pres_e[..., ju] & (n_common >= s.min_overlap)
    gg, kk, pp = np.nonzero(keep)
    win = np.arange(s.window)
    for lo in range(0, len(gg), _BLOCK):
        sl = slice(lo, lo + _BLOCK)
        g, k, p = gg[sl], kk[sl], pp[sl]
        e = ends[k]
        steps = np.maximum(e[:, None] - s.window + 1 + win[None, :], 0)  # (B, W)
        i, j = iu[p], ju[p]
        y = series[g[:, None], steps, i[:, None]]
        x = series[g[:, None], steps, j[:, None]]
        start = s.window - n_common[g, k, p]
        n = len(g)
        if n < _BLOCK:  # pad: one compiled shape
            y = np.concatenate([y, np.zeros((_BLOCK - n,) + y.shape[1:], y.dtype)])
            x = np.concatenate([x, np.zeros((_BLOCK - n,) + x.shape[1:], x.dtype)])
            start = np.concatenate([start, np.full(_BLOCK - n, s.window - 1)])
        f = np.asarray(
            follow_values(jnp.asarray(y), jnp.asarray(x), jnp.asarray(start), s.max_lag)
        )[:n]
        fwd = f > 0
        follow[g[fwd], k[fwd], i[fwd], j[fwd]] = f[fwd]
        follow[g[~fwd], k[~fwd], j[~fwd], i[~fwd]] = -f[~fwd]
    return FollowingNetwork(follow, ends, s.shift, float(s.sigma))


def network_at(
    net: FollowingNetwork, present: np.ndarray, g: np.ndarray, t: np.ndarray
) -> np.ndarray:
    """Binary networks at (g[n], t[n]): (N, A, A) bool edges i -> j among present agents.

    Args:
        present: (N, A) bool, the agents present at (g[n], t[n]).
    """
    present = np.asarray(present, bool)
    edges = net.at(g, t) >= net.sigma
    return edges & present[:, :, None] & present[:, None, :]


def factions(edges: np.ndarray, present: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """mFLICA's factions (its `getFactions`) of binary following networks.

    Initiators: present agents without an outgoing edge. A follower's root is the
    initiator it reaches along edges; when it reaches several, the one with the largest
    faction (most agents reaching it), ties to the lower index; -1 when it reaches none
    (it only feeds a cycle).

    Args:
        edges: (N, A, A) bool, edges[n, i, j]: i follows j (only between present agents).
        present: (N, A) bool.

    Returns:
        root (N, A) int32 (itself for initiators, -1 for absent agents) and initiator
        (N, A) bool.
    """
    edges = np.asarray(edges, bool)
    present = np.asarray(present, bool)
    n, a = present.shape
    initiator = present & ~edges.any(axis=-1)
    reach = edges.copy()
    for _ in range(max(1, (a - 1).bit_length())):  # paths of length <= 2^k
        reach |= np.einsum("nij,njk->nik", reach, reach, dtype=np.int32) > 0
    to_leader = reach & initiator[:, None, :]
    size = (reach & present[:, :, None]).sum(axis=1) + 1  # (N, A) faction size per leader
    score = np.where(to_leader, size[:, None, :], 0)
    best = score.argmax(axis=-1)
    root = np.where(to_leader.any(axis=-1), best, -1)
    root = np.where(initiator, np.arange(a)[None, :], root)
    return np.where(present, root, -1).astype(np.int32), initiator


def mflica_factions(
    ds: Dataset, settings: MflicaSettings | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """mFLICA's own roots and initiators at every step (`factions` of `network_at`).

    Returns:
        root (G, T, A) int32 (-1: absent or feeding a cycle) and initiator (G, T, A) bool.
    """
    net = _cached_network(ds, settings)
    gg, tt = np.meshgrid(np.arange(ds.n_games), np.arange(ds.n_steps), indexing="ij")
    g, t = gg.reshape(-1), tt.reshape(-1)
    present = (ds.agent_present.astype(bool) & ds.valid[:, :, None])[g, t]
    root, init = factions(network_at(net, present, g, t), present)
    shape = (ds.n_games, ds.n_steps, ds.n_agents)
    return root.reshape(shape), init.reshape(shape)


# ------------------------------------------------------------------------- scores


@column_invariant
def mflica_scores(ds: Dataset, settings: MflicaSettings | None = None) -> np.ndarray:
    """mFLICA's following network as leadership scores (the scores contract).

    Tiers, then a softmax of `sharpness` * score over the candidates:

    - goal g: q_ig = motion_i * cos(h_i, g - p_i) - |g - p_i| / goal_dist_scale, the
      heading baseline's goal logit: an initiator follows the goal it walks towards, and
      a follower's ultimate goal is its faction leader's by transitivity;
    - agent j that i follows (edge, degree f >= sigma): max_g q_ig + 1 + f, above every
      goal, and i's strongest edge first;
    - other agents: min_g q_ig - 2 + f, below every goal (max / min over live goals,
      0 when none is alive).

    Returns:
        (G, T, A, A + M) float32 scores obeying the scores contract.
    """
    _check_ds(ds)
    s = MflicaSettings() if settings is None else settings
    net = _cached_network(ds, s)
    return _run(
        ds,
        _scores_kernel,
        (net.follow,),
        shift=s.shift,
        sigma=float(s.sigma),
        sharpness=float(s.sharpness),
        goal_window=s.goal_window,
        inv_dist=1.0 / float(s.goal_dist_scale),
    )


@partial(jax.jit, static_argnames=("shift", "sigma", "sharpness", "goal_window", "inv_dist"))
def _scores_kernel(
    pos: jax.Array,
    present: jax.Array,
    goal_pos: jax.Array,
    alive: jax.Array,
    follow: jax.Array,
    shift: int,
    sigma: float,
    sharpness: float,
    goal_window: int,
    inv_dist: float,
) -> jax.Array:
    a = present.shape[-1]
    f = jnp.take(follow, jnp.arange(present.shape[1]) // shift, axis=1)  # (g, T, A, A)
    motion, cos, dn = heading_terms(pos, present, goal_pos, goal_window, 1.0)
    goals = motion[..., None] * cos[..., a:] - dn[..., a:] * inv_dist  # (g, T, A, M)
    # Tiers relative to the row's live goals keep the heading order among the goals.
    live = alive[:, :, None, :]
    any_live = live.any(axis=-1, keepdims=True)
    # initial= keeps the reductions defined without goals (M = 0), where the tiers are 0.
    top = jnp.where(
        any_live, jnp.where(live, goals, -jnp.inf).max(-1, keepdims=True, initial=-jnp.inf), 0.0
    )
    low = jnp.where(
        any_live, jnp.where(live, goals, jnp.inf).min(-1, keepdims=True, initial=jnp.inf), 0.0
    )
    agents = jnp.where(f >= sigma, top + 1.0 + f, low - 2.0 + f)
    return _finish(sharpness * jnp.concatenate([agents, goals], axis=-1), present, alive)
