"""Pair features: the heading-frame set sees no direction of the plane."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.model.features import (
    DEFAULT_FEATURES,
    LOCAL_FEATURES,
    feature_width,
    pair_features,
    validate_features,
)


def _pairs(rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    f_prev = rng.normal(0, 20, (16, 2))
    f_pos = f_prev + rng.normal(0, 3, (16, 2))
    c_prev = rng.normal(0, 20, (16, 2))
    c_pos = c_prev + rng.normal(0, 3, (16, 2))
    return f_pos, f_prev, c_pos, c_prev


def _rotate(x: np.ndarray, angle: float, shift: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return x @ np.array([[c, s], [-s, c]]) + shift


def test_local_features_do_not_change_when_the_plane_turns_or_moves():
    rng = np.random.default_rng(0)
    pairs = _pairs(rng)
    names = validate_features(LOCAL_FEATURES)
    a = pair_features(names, *map(jnp.asarray, pairs), downsample=2)
    shift = np.array([123.0, -45.0])
    b = pair_features(names, *(jnp.asarray(_rotate(p, 1.1, shift)) for p in pairs), downsample=2)
    # float32 positions of ~150 units carry ~1e-5 of rounding, which the differences keep.
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-4, atol=1e-4)
    # The default set reads velocities in the plane's frame: a turn changes it.
    d = pair_features(DEFAULT_FEATURES, *map(jnp.asarray, pairs), downsample=2)
    e = pair_features(
        DEFAULT_FEATURES, *(jnp.asarray(_rotate(p, 1.1, shift)) for p in pairs), downsample=2
    )
    assert np.abs(np.asarray(d) - np.asarray(e)).max() > 1.0
    assert a.shape == (16, feature_width(names))


def test_local_coordinates_read_ahead_and_left_of_the_follower():
    # The follower walks +x at 2 units a raw step; the candidate is 5 ahead and 3 to its
    # left (+y) and walks -y at 1 unit a step (to the follower's right).
    names = ("follower_speed", "rel_pos_local", "candidate_vel_local")
    f_prev, f_pos = jnp.array([0.0, 0.0]), jnp.array([2.0, 0.0])
    c_prev, c_pos = jnp.array([7.0, 4.0]), jnp.array([7.0, 3.0])
    x = np.asarray(pair_features(names, f_pos, f_prev, c_pos, c_prev, downsample=1))
    np.testing.assert_allclose(x, [2.0, 5.0, 3.0, 0.0, -1.0], atol=1e-6)
    # Standing still: no heading, so no local coordinates.
    x = np.asarray(pair_features(names, f_prev, f_prev, c_pos, c_prev, downsample=1))
    np.testing.assert_allclose(x, [0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-6)


def test_unknown_feature_names_are_named():
    with pytest.raises(LfgError, match="rel_pos_global"):
        validate_features(("rel_pos_global",))
