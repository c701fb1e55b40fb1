"""Hand-made leadership scorers: baselines for the learned model (paper Sec. III-B).

A *scorer* is a callable `Dataset -> w` with w of shape (G, T, A, A + M), float32, the
leadership scores of every follower at every timestep. Every scorer here obeys the
**scores contract** (checked by `validate_scores`):

- candidates of follower i at (g, t): every other agent present at t and every goal
  still alive at t (`candidate_mask`);
- each row is a distribution over those candidates: it sums to 1, w[i, i] = 0, absent
  agents and captured goals get exactly 0;
- a follower that is absent at t gets the uniform row over its candidates (it is not
  evaluated; `lfg.experiments.evaluate` drops it before pruning);
- a follower with no candidate at all (alone, every goal captured) gets the uniform row
  over all goals, so the row still sums to 1;
- without goals (M = 0) a row may also be all zero: the scorer names no leader, the
  follower leads itself (an initiator; `front_scores` does this for a group's front);
- causal: w[:, t] uses only positions, presence and goal states at steps <= t, so every
  scorer can run online.

The scorers are jitted JAX, vectorised over games, time and agents and run on chunks of
games to bound memory (`random_scores` is NumPy). Positions of absent agents are never
read (the ETH/UCY importer fills them with the nearest present position, which may lie
in the future).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from lfg.data.compact import column_invariant
from lfg.data.dataset import Dataset
from lfg.errors import LfgError

__all__ = [
    "Scorer",
    "baseline_scorers",
    "candidate_mask",
    "directional_correlation_scores",
    "front_scores",
    "heading_scores",
    "heading_terms",
    "nearest_scores",
    "random_scores",
    "validate_scores",
]

Scorer = Callable[[Dataset], np.ndarray]

# Entries (T x A x (A + M) per game) handled per chunk of games. The kernels are jitted
# JAX (one compilation per chunk shape: chunks are padded to a fixed number of games) and
# keep a few float32 arrays twice that size, so a chunk peaks at a few hundred MB.
CHUNK_ENTRIES = 4_000_000
_EPS = 1e-9


def _chunk_games(ds: Dataset) -> int:
    per_game = ds.n_steps * ds.n_agents * (ds.n_agents + ds.n_goals)
    return max(1, min(ds.n_games, CHUNK_ENTRIES // max(per_game, 1)))


def _mask(xp: Any, present: Any, alive: Any) -> Any:
    """(g, T, A) present, (g, T, M) alive -> (g, T, A, A + M) candidate mask."""
    a = present.shape[-1]
    agents = present[..., None, :] & ~xp.eye(a, dtype=bool)
    goals = xp.broadcast_to(alive[..., None, :], alive.shape[:-1] + (a, alive.shape[-1]))
    return xp.concatenate([agents, goals], axis=-1)


def candidate_mask(ds: Dataset) -> np.ndarray:
    """(G, T, A, A + M) bool: column k is a candidate leader of follower i at (g, t).

    Agent columns: the other agents present at t. Goal columns: goals alive at t.
    """
    return _mask(np, ds.agent_present.astype(bool), ds.goal_alive.astype(bool))


def _finish(logits: jax.Array, present: jax.Array, alive: jax.Array) -> jax.Array:
    """Logits (g, T, A, A + M) -> contract scores (masked softmax over the candidates).

    Absent followers get uniform rows over their candidates; rows without any candidate
    the uniform row over the goals (the zero row without goals: an initiator).
    """
    a, m = present.shape[-1], alive.shape[-1]
    mask = _mask(jnp, present, alive)
    lg = jnp.where(mask & present[..., None], logits, 0.0)
    lg = jnp.where(mask, lg, -jnp.inf)
    top = lg.max(axis=-1, keepdims=True)
    e = jnp.where(mask, jnp.exp(lg - jnp.where(jnp.isfinite(top), top, 0.0)), 0.0)
    w = e / jnp.maximum(e.sum(axis=-1, keepdims=True), 1e-30)
    fill = jnp.concatenate([jnp.zeros(a), jnp.full(m, 1.0 / max(m, 1))]).astype(w.dtype)
    return jnp.where(mask.any(axis=-1, keepdims=True), w, fill)


def _check_ds(ds: Any) -> None:
    if not isinstance(ds, Dataset):
        raise LfgError("ds", f"expected an lfg.data.Dataset, got {type(ds).__name__}")


def _check_positive(value: Any, field: str, integer: bool = False) -> None:
    ok = isinstance(value, (int, np.integer)) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok or not value > 0 or not np.isfinite(value):
        kind = "an integer" if integer else "a number"
        raise LfgError(field, f"must be {kind} > 0, got {value!r}")


def _run(
    ds: Dataset,
    kernel: Callable[..., jax.Array],
    per_game: tuple[np.ndarray, ...] = (),
    **static: Any,
) -> np.ndarray:
    """kernel(pos, present, goal_pos, alive, *per_game, **static) over chunks of games
    -> (G, T, A, A + M); per_game: further arrays with the games on their first axis.

    The last chunk is padded with copies of its last game, so every chunk has one shape.
    """
    g, t, a, m = ds.n_games, ds.n_steps, ds.n_agents, ds.n_goals
    n = _chunk_games(ds)
    out = np.empty((g, t, a, a + m), np.float32)
    for lo in range(0, g, n):
        idx = np.minimum(np.arange(lo, lo + n), g - 1)
        res = kernel(
            jnp.asarray(ds.agent_pos[idx], jnp.float32),
            jnp.asarray(ds.agent_present[idx], bool),
            jnp.asarray(ds.goal_pos[idx], jnp.float32),
            jnp.asarray(ds.goal_alive[idx], bool),
            *(jnp.asarray(x[idx]) for x in per_game),
            **static,
        )
        out[lo : lo + n] = np.asarray(res)[: min(n, g - lo)]
    return out


def _norm(x: jax.Array) -> jax.Array:
    return jnp.sqrt((x * x).sum(axis=-1))


def _candidate_pos(pos: jax.Array, goal_pos: jax.Array) -> jax.Array:
    """(g, T, A, 2), (g, M, 2) -> (g, T, A + M, 2) positions of every column."""
    g, t = pos.shape[:2]
    goals = jnp.broadcast_to(goal_pos[:, None], (g, t) + goal_pos.shape[1:])
    return jnp.concatenate([pos, goals], axis=2)


@column_invariant
def heading_scores(
    ds: Dataset,
    window: int = 10,
    sharpness: float = 4.0,
    dist_scale: float | None = 100.0,
    speed: float = 1.0,
) -> np.ndarray:
    """Heading heuristic: the leader is the candidate the follower is walking towards.

    Heading h_i(t) = p_i(t) - p_i(t0), t0 = max(t - window, start of i's current
    presence run). For candidate k at q_k(t) (agent position now, or goal position):

        logit_ik = sharpness * motion_i * cos(h_i, q_k - p_i) - |q_k - p_i| / dist_scale
        motion_i = min(1, |h_i| / (speed * (t - t0)))     (0 when t = t0)

    then a softmax over the candidates. `motion` fades the heading term out for an agent
    that stands still (its heading is noise), leaving the distance term: a waiting agent
    is taken to follow the nearest candidate. `dist_scale=None` drops the distance term.

    Args:
        window: steps of displacement that define the heading (>= 1).
        sharpness: weight of the cosine in the softmax (> 0).
        dist_scale: plane units per unit of logit for the distance penalty (> 0), or None.
        speed: units per step of a moving agent (simulated humans and the ETH/UCY import
            both move ~1 unit per step).

    Returns:
        (G, T, A, A + M) float32 scores obeying the scores contract (module docstring).
    """
    _check_ds(ds)
    _check_positive(window, "window", integer=True)
    _check_positive(sharpness, "sharpness")
    _check_positive(speed, "speed")
    if dist_scale is not None:
        _check_positive(dist_scale, "dist_scale")
    return _run(
        ds,
        _heading_kernel,
        window=int(window),
        sharpness=float(sharpness),
        inv_dist=0.0 if dist_scale is None else 1.0 / float(dist_scale),
        speed=float(speed),
    )


@partial(jax.jit, static_argnames=("window", "sharpness", "inv_dist", "speed"))
def _heading_kernel(
    pos: jax.Array,
    present: jax.Array,
    goal_pos: jax.Array,
    alive: jax.Array,
    window: int,
    sharpness: float,
    inv_dist: float,
    speed: float,
) -> jax.Array:
    motion, cos, dn = heading_terms(pos, present, goal_pos, window, speed)
    logits = (sharpness * motion)[..., None] * cos - dn * inv_dist
    return _finish(logits, present, alive)


def heading_terms(
    pos: jax.Array, present: jax.Array, goal_pos: jax.Array, window: int, speed: float
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The parts of the heading logits (`heading_scores`; also mFLICA's goal rule).

    Args:
        pos: (g, T, A, 2) positions; present: (g, T, A) bool; goal_pos: (g, M, 2).

    Returns:
        motion (g, T, A) in [0, 1], cos (g, T, A, A + M) = cos(h_i, q_k - p_i) and the
        distance dn (g, T, A, A + M) = |q_k - p_i|.
    """
    t = present.shape[1]
    steps = jnp.arange(t)[None, :, None]
    prev = jnp.concatenate([jnp.zeros_like(present[:, :1]), present[:, :-1]], axis=1)
    # Start of the presence run containing t: positions before it are not this track's.
    run_start = jax.lax.cummax(jnp.where(present & ~prev, steps, 0), axis=1)
    back = jnp.maximum(steps - window, run_start)  # (g, T, A)
    elapsed = (steps - back).astype(jnp.float32)
    h = pos - jnp.take_along_axis(pos, back[..., None], axis=1)  # (g, T, A, 2)
    hn = _norm(h)
    motion = jnp.where(elapsed > 0, jnp.minimum(1.0, hn / (speed * jnp.maximum(elapsed, 1))), 0.0)
    d = _candidate_pos(pos, goal_pos)[:, :, None] - pos[:, :, :, None]  # (g, T, A, A+M, 2)
    dn = _norm(d)
    cos = (h[:, :, :, None, :] * d).sum(axis=-1) / jnp.maximum(hn[..., None] * dn, _EPS)
    return motion, cos, dn


@column_invariant
def nearest_scores(ds: Dataset, dist_scale: float = 100.0) -> np.ndarray:
    """Proximity baseline: softmax of -distance / dist_scale over the candidates.

    The heading heuristic without its heading term; a check that a scorer does more than
    "follow whoever is closest".

    Returns:
        (G, T, A, A + M) float32 scores obeying the scores contract.
    """
    _check_ds(ds)
    _check_positive(dist_scale, "dist_scale")
    return _run(ds, _nearest_kernel, inv_dist=1.0 / float(dist_scale))


@partial(jax.jit, static_argnames=("inv_dist",))
def _nearest_kernel(pos, present, goal_pos, alive, inv_dist: float) -> jax.Array:
    d = _candidate_pos(pos, goal_pos)[:, :, None] - pos[:, :, :, None]
    return _finish(-_norm(d) * inv_dist, present, alive)


@column_invariant
def front_scores(
    ds: Dataset, window: int = 10, reach: float = 3.0, sharpness: float = 2.0
) -> np.ndarray:
    """Front-of-group heuristic: a follower follows the agent furthest ahead of it in its
    group; the group's front leads itself (without goals) or the goal it heads for.

    With h_i the heading of `heading_scores` and s(t) the median nearest-neighbour
    distance of the present agents (the group's spacing, so the rule has no units):
    agent k is *ahead* of i when its projection a_ik = (p_k - p_i) . h_i / |h_i| is
    positive and |p_k - p_i| <= reach * s(t). Among those,

        logit_ik = sharpness * a_ik / s(t)

    and a softmax. An agent with nobody ahead (or standing still) gets the zero row when
    there are no goals (an initiator), else heading's goal logits.

    Args:
        window: steps of displacement that define the heading (>= 1).
        reach: how far, in spacings, the group extends around a follower (> 0).
        sharpness: weight of the lead distance in spacings (> 0).

    Returns:
        (G, T, A, A + M) float32 scores obeying the scores contract.
    """
    _check_ds(ds)
    _check_positive(window, "window", integer=True)
    _check_positive(reach, "reach")
    _check_positive(sharpness, "sharpness")
    return _run(
        ds, _front_kernel, window=int(window), reach=float(reach), sharpness=float(sharpness)
    )


@partial(jax.jit, static_argnames=("window", "reach", "sharpness"))
def _front_kernel(
    pos: jax.Array,
    present: jax.Array,
    goal_pos: jax.Array,
    alive: jax.Array,
    window: int,
    reach: float,
    sharpness: float,
) -> jax.Array:
    a, m = present.shape[-1], alive.shape[-1]
    motion, cos, dn = heading_terms(pos, present, goal_pos, window, 1.0)
    pair = present[..., None, :] & present[..., :, None] & ~jnp.eye(a, dtype=bool)
    nn = jnp.where(pair, dn[..., :a], jnp.inf).min(axis=-1)  # (g, T, A)
    nn = jnp.where(present & jnp.isfinite(nn), nn, jnp.nan)
    spacing = jnp.nan_to_num(jnp.nanmedian(nn, axis=-1), nan=1.0)  # (g, T)
    spacing = jnp.maximum(spacing, _EPS)[..., None, None]
    ahead = dn[..., :a] * cos[..., :a]
    group = pair & (ahead > 0) & (dn[..., :a] <= reach * spacing) & (motion[..., None] > 0)
    lead = jnp.where(group, sharpness * ahead / spacing, -jnp.inf)
    top = jnp.where(group.any(-1, keepdims=True), lead.max(-1, keepdims=True), 0.0)
    e = jnp.where(group, jnp.exp(lead - top), 0.0)
    w_agents = e / jnp.maximum(e.sum(-1, keepdims=True), _EPS)
    front = ~group.any(-1) & present
    if m == 0:
        return jnp.where(present[..., None], w_agents, _finish(jnp.zeros_like(dn), present, alive))
    # A front agent heads for a goal: heading's goal rule (agents far below any goal, so
    # that with every goal captured the row is uniform over the agents instead).
    goals = _finish(
        jnp.concatenate(
            [jnp.full_like(dn[..., :a], -1e9), (4.0 * motion)[..., None] * cos[..., a:]],
            axis=-1,
        ),
        present,
        alive,
    )
    w = jnp.concatenate([w_agents, jnp.zeros_like(dn[..., a:])], axis=-1)
    return jnp.where(front[..., None], goals, jnp.where(present[..., None], w, goals))


def _unit_velocity(pos: jax.Array, present: jax.Array) -> jax.Array:
    """(g, T, A, 2) unit step direction p(t) - p(t-1); 0 at t = 0, when absent at t or
    t - 1, or when the agent did not move."""
    d = jnp.concatenate([jnp.zeros_like(pos[:, :1]), pos[:, 1:] - pos[:, :-1]], axis=1)
    ok = jnp.concatenate([jnp.zeros_like(present[:, :1]), present[:, 1:] & present[:, :-1]], axis=1)
    n = _norm(d)[..., None]
    return jnp.where(ok[..., None] & (n > _EPS), d / jnp.maximum(n, _EPS), 0.0)


def _window_mean(x: jax.Array, window: int) -> jax.Array:
    """Mean of x over steps (t - window, t] along axis 1 (fewer steps near t = 0)."""
    # associative_scan: ~3x faster than jnp.cumsum on CPU; output t still reads only
    # inputs <= t, so the window stays causal.
    cs = jax.lax.associative_scan(jnp.add, x, axis=1)
    if window < x.shape[1]:
        pad = jnp.zeros_like(cs[:, :window])
        cs = cs - jnp.concatenate([pad, cs[:, :-window]], axis=1)
    n = jnp.minimum(jnp.arange(1, x.shape[1] + 1), window).astype(x.dtype)
    return cs / n.reshape((1, -1) + (1,) * (x.ndim - 2))


def directional_correlation_scores(
    ds: Dataset,
    max_lag: int = 10,
    window: int = 100,
    sharpness: float = 4.0,
    require_lead: bool = True,
) -> np.ndarray:
    """Time-delayed directional correlation (Nagy, Akos, Biro & Vicsek, Nature 2010).

    With v_i(t) the unit step direction of agent i (0 when it stands still or was absent):

        C_ij(tau)(t) = mean over t' in (t - window, t] of v_i(t') . v_j(t' - tau)

    j leads i when i's heading copies j's heading of tau steps earlier. Agent candidate j:
    peak_ij = max_{1 <= tau <= max_lag} C_ij(tau). Goal candidate g (stationary, so it
    "leads" at every delay): C_ig = mean over the same window of v_i(t') . u_ig(t'), u_ig
    the unit direction from i to g at t'. Scores: softmax over the candidates of
    sharpness * (peak_ij or C_ig).

    `require_lead=True` (default) is Nagy's criterion: j leads i only if the correlation
    peaks at a positive delay, tau*_ij > 0, i.e. peak_ij > max(C_ij(0), peak_ji)
    (negative delays of (i, j) are positive delays of (j, i)). A candidate that does not
    lead gets peak_ij - 2, below every leading candidate and every goal with
    C_ig > peak_ij - 2. `require_lead=False` scores every agent by peak_ij.

    Only steps <= t enter (negative delays are read from the same causal window), so the
    scores are causal. An agent that stands still has C = 0 for every candidate.

    Args:
        max_lag: largest delay tau in steps (>= 1).
        window: steps averaged in C (>= 1).
        sharpness: softmax weight (> 0); C lies in [-1, 1].
        require_lead: apply Nagy's positive-delay criterion (see above).

    Returns:
        (G, T, A, A + M) float32 scores obeying the scores contract.
    """
    _check_ds(ds)
    _check_positive(max_lag, "max_lag", integer=True)
    _check_positive(window, "window", integer=True)
    _check_positive(sharpness, "sharpness")
    return _run(
        ds,
        _dc_kernel,
        max_lag=int(max_lag),
        window=int(window),
        sharpness=float(sharpness),
        require_lead=bool(require_lead),
    )


@partial(jax.jit, static_argnames=("max_lag", "window", "sharpness", "require_lead"))
def _dc_kernel(
    pos: jax.Array,
    present: jax.Array,
    goal_pos: jax.Array,
    alive: jax.Array,
    max_lag: int,
    window: int,
    sharpness: float,
    require_lead: bool,
) -> jax.Array:
    v = _unit_velocity(pos, present)  # (g, T, A, 2)
    t = v.shape[1]

    def corr(tau: jax.Array) -> jax.Array:
        # C[..., i, j](tau) = window mean of v_i(t') . v_j(t' - tau)
        lagged = jnp.roll(v, tau, axis=1)
        lagged = jnp.where((jnp.arange(t) >= tau)[None, :, None, None], lagged, 0.0)
        prod = (
            v[..., :, None, 0] * lagged[..., None, :, 0]
            + v[..., :, None, 1] * lagged[..., None, :, 1]
        )
        return _window_mean(prod, window)

    def body(tau: int, peak: jax.Array) -> jax.Array:
        return jnp.maximum(peak, corr(tau))

    peak = jax.lax.fori_loop(2, max_lag + 1, body, corr(jnp.asarray(1)))
    if require_lead:
        zero = _window_mean(jnp.einsum("gtik,gtjk->gtij", v, v), window)
        lead = peak > jnp.maximum(zero, jnp.swapaxes(peak, -1, -2))
        peak = jnp.where(lead, peak, peak - 2.0)
    to_goal = goal_pos[:, None, None] - pos[:, :, :, None]  # (g, T, A, M, 2)
    to_goal = to_goal / jnp.maximum(_norm(to_goal), _EPS)[..., None]
    c_goal = _window_mean(jnp.einsum("gtak,gtamk->gtam", v, to_goal), window)
    return _finish(sharpness * jnp.concatenate([peak, c_goal], axis=-1), present, alive)


def random_scores(ds: Dataset, seed: int = 0, jitter: float = 1e-3) -> np.ndarray:
    """Uniform scores over the candidates, with a tiny random jitter to break ties.

    w_ik ∝ 1 + jitter * u_ik, u ~ U(0, 1), drawn per (game, t, i, k) from
    `default_rng((seed, game_id))`: a game's scores do not depend on which other games
    are scored with it or on its later steps. Then the row-wise argmax is a uniformly
    random candidate, the paper's random policy (chance 1 / (|G| + |I| - 1) with present
    candidates); `jitter=0` gives exact uniform rows (ties then go to the lowest column).

    Returns:
        (G, T, A, A + M) float32 scores obeying the scores contract.
    """
    _check_ds(ds)
    if isinstance(jitter, bool) or not isinstance(jitter, (int, float)) or not 0 <= jitter < 1:
        raise LfgError("jitter", f"must be a number in [0, 1), got {jitter!r}")
    a, m = ds.n_agents, ds.n_goals
    out = np.empty((ds.n_games, ds.n_steps, a, a + m), np.float32)
    goals_only = np.concatenate([np.zeros(a), np.full(m, 1.0 / m)]).astype(np.float32)
    for g in range(ds.n_games):
        present = ds.agent_present[g].astype(bool)
        mask = _mask(np, present, ds.goal_alive[g].astype(bool))  # (T, A, A + M)
        w = mask.astype(np.float32)
        if jitter > 0:
            rng = np.random.default_rng((int(seed), int(ds.game_id[g]) & 0x7FFFFFFFFFFFFFFF))
            u = rng.random(w.shape, dtype=np.float32)
            w *= np.where(present[..., None], 1.0 + jitter * u, 1.0)
        s = w.sum(axis=-1, keepdims=True)
        out[g] = np.where(s > 0, w / np.maximum(s, 1e-30), goals_only)
    return out


def validate_scores(ds: Dataset, w: Any, atol: float = 1e-4) -> np.ndarray:
    """Check w against the scores contract for `ds`; return it as float32 NumPy.

    Checks: shape (G, T, A, A + M), finite, >= 0, zero outside the candidates of present
    followers that have any (`candidate_mask`), w[i, i] = 0, rows summing to 1 within
    `atol` (every row, absent followers included).

    Raises:
        LfgError("w", ...) naming the first offending (game, t, agent[, column]).
    """
    _check_ds(ds)
    try:
        arr = np.asarray(w, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise LfgError("w", f"not a numeric array: {e}") from None
    a, m = ds.n_agents, ds.n_goals
    shape = (ds.n_games, ds.n_steps, a, a + m)
    if arr.shape != shape:
        raise LfgError("w", f"expected shape (G, T, A, A + M) = {shape}, got {arr.shape}")

    def first(bad: np.ndarray) -> str:
        return str(tuple(int(x) for x in np.argwhere(bad)[0]))

    if not np.isfinite(arr).all():
        raise LfgError(
            "w", f"non-finite entry at (game, t, agent, column) {first(~np.isfinite(arr))}"
        )
    if (arr < 0).any():
        raise LfgError("w", f"negative entry at (game, t, agent, column) {first(arr < 0)}")
    diag = arr[..., np.arange(a), np.arange(a)]
    if (diag != 0).any():
        raise LfgError("w", f"w[i, i] must be 0; nonzero at (game, t, agent) {first(diag != 0)}")
    mask = candidate_mask(ds)
    # Rows without any candidate are uniform over all goals (the contract's fallback).
    off = (arr > 0) & ~mask & ds.agent_present[..., None] & mask.any(axis=-1, keepdims=True)
    if off.any():
        raise LfgError(
            "w",
            "a present follower gives weight to an absent agent or a captured goal at "
            f"(game, t, agent, column) {first(off)}",
        )
    sums = arr.sum(axis=-1)
    bad = np.abs(sums - 1.0) > atol
    if m == 0:
        bad &= np.abs(sums) > atol  # an all-zero row: an initiator
    if bad.any():
        allowed = "1 (or 0 without goals)" if m == 0 else "1"
        raise LfgError("w", f"row does not sum to {allowed} at (game, t, agent) {first(bad)}")
    return arr


def baseline_scorers() -> dict[str, Scorer]:
    """The baselines with their default parameters, by name (for `evaluate_graph`).

    "mflica" is the peer method of `lfg.graph.mflica` (imported here, not at the top:
    that module builds on this one).
    """
    from lfg.graph.mflica import mflica_scores

    return {
        "heading": heading_scores,
        "directional_correlation": directional_correlation_scores,
        "front": front_scores,
        "mflica": mflica_scores,
        "nearest": nearest_scores,
        "random": random_scores,
    }
