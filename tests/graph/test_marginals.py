"""Edge marginals: brute-force enumeration, Laplacian reference, float32 stability, jit."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lfg.graph import (
    edge_marginals,
    edge_marginals_numpy,
    edge_marginals_unchecked,
    random_weights_numpy,
)
from lfg.graph.brute import acyclic_assignments, brute_force_marginals
from lfg.graph.validate import reaches_goal


def test_assignment_count_matches_cayley_formula() -> None:
    # Rooted forests on A labelled nodes with M root choices: M (A + M)^(A - 1).
    for n_agents, n_goals in [(1, 1), (2, 1), (3, 2), (4, 3)]:
        got = len(acyclic_assignments(n_agents, n_goals))
        assert got == n_goals * (n_agents + n_goals) ** (n_agents - 1)


def _feasible(w: np.ndarray) -> np.ndarray:
    """Give agents that cannot reach a goal some goal-0 mass (keeps shapes fixed)."""
    n_agents = w.shape[-2]
    w = w.copy()
    w[..., n_agents] += 0.1 * ~reaches_goal(w)
    return w / w.sum(axis=-1, keepdims=True)


@pytest.mark.parametrize(("n_agents", "n_goals"), [(1, 1), (2, 1), (2, 3), (3, 2), (4, 3)])
def test_marginals_match_brute_force(n_agents: int, n_goals: int) -> None:
    rng = np.random.default_rng(10 * n_agents + n_goals)
    ws = _feasible(
        np.concatenate(
            [
                random_weights_numpy(rng, n_agents, n_goals, (4,)),
                random_weights_numpy(rng, n_agents, n_goals, (4,), zero_frac=0.5),
                random_weights_numpy(rng, n_agents, n_goals, (4,), concentration=0.05),
            ]
        )
    )
    brute = np.stack([brute_force_marginals(w) for w in ws])
    got = edge_marginals(ws)
    assert got.shape == ws.shape and got.dtype == np.float32
    np.testing.assert_allclose(got, brute, atol=2e-6)
    np.testing.assert_allclose(got.sum(axis=-1), 1.0, atol=1e-6)
    assert (got[ws == 0] == 0).all()
    ref = edge_marginals_numpy(ws[:8])  # Laplacian inverse: fine unless weights are peaked
    np.testing.assert_allclose(ref, brute[:8], atol=1e-10)


def test_hand_computed_two_agents() -> None:
    # Z = r0 r1 + w01 r1 + w10 r0 = .2*.5 + .8*.5 + .5*.2 = 0.6.
    w = np.array([[0.0, 0.8, 0.2], [0.5, 0.0, 0.5]])
    expected = np.array([[0.0, 0.4 / 0.6, 0.2 / 0.6], [0.1 / 0.6, 0.0, 0.5 / 0.6]])
    np.testing.assert_allclose(edge_marginals(w), expected, atol=1e-6)


@pytest.mark.parametrize("eps", [1e-8, 1e-20, 1e-30])
def test_float32_stable_when_laplacian_is_nearly_singular(eps: float) -> None:
    # 0 -> 1 -> 2 -> 0 carry almost all mass; exits of size eps, 2 eps, 3 eps. The
    # answer does not depend on eps; a float32 (and here float64) Laplacian is singular.
    w = np.array([[0, 1 - eps, 0, eps], [0, 0, 1 - 2 * eps, 2 * eps], [1 - 3 * eps, 0, 0, 3 * eps]])
    expected = np.array([[0, 5, 0, 1], [0, 0, 4, 2], [3, 0, 0, 3]]) / np.array([[6], [6], [6]])
    np.testing.assert_allclose(edge_marginals(w), expected, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(brute_force_marginals(w), expected, rtol=1e-6, atol=1e-7)


def test_batched_jit_without_retrace() -> None:
    @jax.jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def f(w: jax.Array) -> jax.Array:
        return edge_marginals_unchecked(w)

    rng = np.random.default_rng(0)
    for _ in range(2):
        w = random_weights_numpy(rng, 3, 2, (2, 4))
        w[1, 3] = [[0, 1, 0, 0, 0], [1, 0, 0, 0, 0], [0, 0, 0, 1, 0]]  # 0 <-> 1 closed cycle
        out = f(jnp.asarray(w, dtype=jnp.float32))
    assert out.shape == (2, 4, 3, 5)
    np.testing.assert_allclose(out[0], edge_marginals_numpy(w[0]), atol=1e-5)
    assert jnp.isnan(out[1, 3]).all()  # no positive-probability assignment: undefined
