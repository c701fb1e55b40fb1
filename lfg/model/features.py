"""Per-observation features of one (follower, candidate) pair.

Every feature at observation s depends only on positions at observations s and s - 1
(the previous down-sampled observation), so the same function serves whole-sequence
training and one-observation-at-a-time streaming (causal by construction).

Positions are in the game's units (a 500 x 500 plane); velocities are divided by the
down-sampling factor so that they read "units per raw step" whatever the factor (a human
moves at most 1, the robot 5). The preprocessing step standardises every feature with
statistics fitted on training data, so no hand scaling is needed here.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax.numpy as jnp
from jax import Array

from lfg.errors import LfgError

# name -> (width, what it is). Order of a feature set is the order of the input columns.
FEATURES: dict[str, tuple[int, str]] = {
    "follower_vel": (2, "follower displacement since the previous observation, per raw step"),
    "candidate_vel": (2, "candidate displacement per raw step (always 0 for goals)"),
    "rel_pos": (2, "candidate position minus follower position"),
    "dist": (1, "distance follower -> candidate"),
    "closing_speed": (1, "decrease of that distance since the previous observation, per step"),
    "cos_heading": (1, "cos of the angle between follower velocity and direction to candidate"),
    "candidate_cos": (1, "cos of the angle between candidate velocity and direction to follower"),
    "rel_vel": (2, "candidate velocity minus follower velocity"),
    "follower_pos": (2, "follower absolute position (walls shape the motion)"),
    "candidate_pos": (2, "candidate absolute position"),
    "follower_speed": (1, "length of the follower's displacement per raw step"),
    "rel_pos_local": (2, "rel_pos in the follower's heading frame: ahead, to its left"),
    "candidate_vel_local": (2, "candidate_vel in the follower's heading frame"),
}

# The same cues with no direction of the plane in them: positions and velocities seen from
# the follower's heading (an agent standing still sees zeros). Flocks and crowds move any
# way across the plane, so a model for them should not learn which way is "up".
LOCAL_FEATURES: tuple[str, ...] = (
    "follower_speed",
    "rel_pos_local",
    "dist",
    "candidate_vel_local",
    "closing_speed",
    "cos_heading",
    "candidate_cos",
)

# The default: what a human would look at to tell whom i follows -- where i heads (its
# velocity and the cosine to each candidate), where the candidate is (relative position
# and distance), whether i closes in on it, and whether the candidate itself moves.
DEFAULT_FEATURES: tuple[str, ...] = (
    "follower_vel",
    "rel_pos",
    "dist",
    "candidate_vel",
    "closing_speed",
    "cos_heading",
    "candidate_cos",
)

# Below this squared length a vector has no direction: its cosine reads 0 ("no evidence").
_DIR_EPS = 1e-6


def validate_features(names: Sequence[str]) -> tuple[str, ...]:
    """Return the feature set as a tuple; raise `LfgError` for unknown or repeated names."""
    if isinstance(names, str):
        raise LfgError("features", f"expected a sequence of names, got the string {names!r}")
    names = tuple(names)
    if not names:
        raise LfgError("features", f"need at least one feature; known: {sorted(FEATURES)}")
    unknown = [n for n in names if n not in FEATURES]
    if unknown:
        raise LfgError("features", f"unknown feature(s) {unknown}; known: {sorted(FEATURES)}")
    if len(set(names)) != len(names):
        raise LfgError("features", f"repeated feature names in {list(names)}")
    return names


def feature_width(names: Sequence[str]) -> int:
    """Number of input columns of a (validated) feature set."""
    return sum(FEATURES[n][0] for n in names)


def _cos(u: Array, v: Array) -> Array:
    dot = (u * v).sum(-1, keepdims=True)
    nu = (u * u).sum(-1, keepdims=True)
    nv = (v * v).sum(-1, keepdims=True)
    ok = (nu > _DIR_EPS) & (nv > _DIR_EPS)
    return jnp.where(ok, dot * jnp.reciprocal(jnp.sqrt(jnp.where(ok, nu * nv, 1.0))), 0.0)


def pair_features(
    names: Sequence[str],
    f_pos: Array,
    f_prev: Array,
    c_pos: Array,
    c_prev: Array,
    downsample: int,
) -> Array:
    """Features of pairs (follower f, candidate c); all inputs broadcast together.

    Args:
        names: a validated feature set (see `validate_features`).
        f_pos, f_prev: follower position now and at the previous observation.
        c_pos, c_prev: candidate position now and at the previous observation (a goal
            passes the same array twice).
        downsample: raw steps between observations (velocity scale).
    Returns (..., F) float32 with F = `feature_width(names)`.
    """
    shape = jnp.broadcast_shapes(f_pos.shape, c_pos.shape)
    f_pos, f_prev, c_pos, c_prev = (
        jnp.broadcast_to(x, shape) for x in (f_pos, f_prev, c_pos, c_prev)
    )
    inv_k = 1.0 / float(downsample)
    fv = (f_pos - f_prev) * inv_k
    cv = (c_pos - c_prev) * inv_k
    rel = c_pos - f_pos
    dist = jnp.sqrt((rel * rel).sum(-1, keepdims=True))
    fs = jnp.sqrt((fv * fv).sum(-1, keepdims=True))
    moving = fs * fs > _DIR_EPS
    u = jnp.where(moving, fv / jnp.where(moving, fs, 1.0), 0.0)  # follower heading

    def local(v: Array) -> Array:
        ahead = (v * u).sum(-1, keepdims=True)
        left = v[..., 1:2] * u[..., 0:1] - v[..., 0:1] * u[..., 1:2]
        return jnp.concatenate([ahead, left], axis=-1)

    rel_prev = c_prev - f_prev
    dist_prev = jnp.sqrt((rel_prev * rel_prev).sum(-1, keepdims=True))
    cols = {
        "follower_vel": lambda: fv,
        "candidate_vel": lambda: cv,
        "rel_pos": lambda: rel,
        "dist": lambda: dist,
        "closing_speed": lambda: (dist_prev - dist) * inv_k,
        "cos_heading": lambda: _cos(fv, rel),
        "candidate_cos": lambda: _cos(cv, -rel),
        "rel_vel": lambda: cv - fv,
        "follower_pos": lambda: f_pos,
        "candidate_pos": lambda: c_pos,
        "follower_speed": lambda: fs,
        "rel_pos_local": lambda: local(rel),
        "candidate_vel_local": lambda: local(cv),
    }
    return jnp.concatenate([cols[n]() for n in names], axis=-1).astype(jnp.float32)
