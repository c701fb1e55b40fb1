"""Greedy pruning: valid assignments, paper's cycle rule, JAX == NumPy reference, jit."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lfg.graph import (
    prune,
    prune_greedy_numpy,
    prune_greedy_unchecked,
    random_weights_numpy,
    validate_leader,
)

SHAPES = [(1, 1), (2, 1), (3, 2), (4, 3), (5, 1), (6, 4)]


def _check_valid(w: np.ndarray, leader: np.ndarray) -> None:
    n_agents, n_cols = w.shape[-2:]
    assert leader.shape == w.shape[:-1]
    assert leader.dtype == np.int32
    validate_leader(leader, n_agents, n_cols - n_agents)  # range, no self-edge, no cycle


@pytest.mark.parametrize(("n_agents", "n_goals"), SHAPES)
def test_jax_greedy_matches_numpy_reference(n_agents: int, n_goals: int) -> None:
    rng = np.random.default_rng(n_agents * 10 + n_goals)
    w = np.concatenate(
        [
            random_weights_numpy(rng, n_agents, n_goals, (40,)),
            random_weights_numpy(rng, n_agents, n_goals, (40,), zero_frac=0.4),
            random_weights_numpy(rng, n_agents, n_goals, (40,), levels=3),  # many ties
        ]
    ).astype(np.float32)
    got = prune(w)  # the jitted JAX greedy
    _check_valid(w, got)
    np.testing.assert_array_equal(got, prune_greedy_numpy(w))


@settings(max_examples=150, derandomize=True, deadline=None)
@given(
    n_agents=st.integers(1, 6),
    n_goals=st.integers(1, 4),
    zeros=st.sampled_from([0.0, 0.3, 0.7]),
    seed=st.integers(0, 2**32 - 1),
)
def test_numpy_greedy_is_valid(n_agents: int, n_goals: int, zeros: float, seed: int) -> None:
    w = random_weights_numpy(np.random.default_rng(seed), n_agents, n_goals, zero_frac=zeros)
    leader = prune_greedy_numpy(w)
    _check_valid(w, leader)
    # The most confident agent always gets its top choice.
    top = int(np.argmax(w.max(axis=-1)))
    assert leader[top] == int(np.argmax(w[top]))


def test_cycle_is_broken_by_next_most_probable_edge() -> None:
    # 0 and 1 want each other; 0 is surer, so 1 takes its next choice (goal 1, column 3).
    w = np.array([[0.0, 0.9, 0.1, 0.0], [0.8, 0.0, 0.05, 0.15]])
    np.testing.assert_array_equal(prune(w), [1, 3])
    # Ties between agents go to the lower index (it is processed first).
    w = np.array([[0.0, 0.9, 0.1], [0.9, 0.0, 0.1]])
    np.testing.assert_array_equal(prune(w), [1, 2])


def test_longer_cycle_and_batch_shape() -> None:
    # 0 -> 1 -> 2 -> 0 all preferred; 2 is least sure, it breaks the cycle.
    w = np.array(
        [[0.0, 0.9, 0.0, 0.1], [0.0, 0.0, 0.8, 0.2], [0.7, 0.0, 0.0, 0.3]], dtype=np.float32
    )
    np.testing.assert_array_equal(prune(w), [1, 2, 3])
    batch = np.broadcast_to(w, (2, 3) + w.shape)
    out = prune(batch)
    assert out.shape == (2, 3, 3)
    np.testing.assert_array_equal(out, np.broadcast_to([1, 2, 3], (2, 3, 3)))


def test_jit_does_not_retrace_and_batches() -> None:
    @jax.jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def f(w: jax.Array) -> jax.Array:
        return prune_greedy_unchecked(w)

    rng = np.random.default_rng(0)
    for _ in range(2):
        w = random_weights_numpy(rng, 4, 2, (2, 3)).astype(np.float32)
        out = f(jnp.asarray(w))
    assert out.shape == (2, 3, 4)
    np.testing.assert_array_equal(out, prune_greedy_numpy(w))
