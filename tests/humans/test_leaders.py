import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.humans.leaders import (
    balanced_leaders,
    check_leaders,
    enumerate_leader_configs,
    is_acyclic,
    sample_leaders,
)


def acyclic_np(lead, a):
    for i in range(a):
        seen, cur = set(), i
        while cur < a:
            if cur in seen or lead[cur] == cur:
                return False
            seen.add(cur)
            cur = lead[cur]
    return True


@pytest.mark.parametrize(("a", "m"), [(1, 1), (2, 1), (2, 2), (3, 2), (4, 3)])
def test_enumeration_counts_rooted_forests(a, m):
    configs = enumerate_leader_configs(a, m)
    assert len(configs) == m * (a + m) ** (a - 1)
    assert len({tuple(c) for c in configs}) == len(configs)
    assert all(acyclic_np(c, a) for c in configs)


def test_is_acyclic_matches_brute_force():
    a, m = 3, 2
    for combo in itertools.product(range(a + m), repeat=a):
        assert bool(is_acyclic(jnp.asarray(combo), a)) == acyclic_np(combo, a)


def test_sampled_structures_are_valid_and_roughly_uniform():
    lead = np.asarray(sample_leaders(jax.random.key(0), 2, 2, 8000))
    assert lead.shape == (2, 8000)
    assert all(acyclic_np(lead[:, g], 2) for g in range(200))
    _, counts = np.unique(lead.T, axis=0, return_counts=True)
    assert len(counts) == 8 and counts.min() > 0.8 * 1000 and counts.max() < 1.2 * 1000
    big = sample_leaders(jax.random.key(1), 6, 4, 500)
    assert bool(is_acyclic(big, 6).all())


def test_balanced_leaders_cover_every_configuration_equally():
    lead = balanced_leaders(jax.random.key(0), 2, 2, 80)
    _, counts = np.unique(lead.T, axis=0, return_counts=True)
    assert counts.tolist() == [10] * 8
    lead3 = balanced_leaders(jax.random.key(0), 3, 2, 100)
    _, counts = np.unique(lead3.T, axis=0, return_counts=True)
    assert len(counts) == 50 and set(counts.tolist()) == {2}


def test_check_leaders_errors():
    assert check_leaders([2, 0], 2, 1).tolist() == [2, 0]
    with pytest.raises(LfgError, match="cyclic"):
        check_leaders([1, 0], 2, 1)
    with pytest.raises(LfgError, match="itself"):
        check_leaders([0, 2], 2, 1)
    with pytest.raises(LfgError, match=r"0\.\.2"):
        check_leaders([5, 2], 2, 1)
