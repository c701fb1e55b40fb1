"""Leader structures: acyclicity, enumeration and sampling (paper Sec. II, Sec. III-A).

A leader assignment `leader` has shape (A,) (or (A, *B)) with values in [0, A + M):
agent columns then goal columns. It is valid when no agent leads itself and every chain
of leaders ends at a goal (no cycles).
"""

from __future__ import annotations

import itertools
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError


def is_acyclic(leader: jax.Array, n_agents: int) -> jax.Array:
    """(*B) bool: every chain of leaders ends at a goal, and no agent leads itself."""
    cols = jnp.asarray(leader)
    a = n_agents
    cur = cols
    for _ in range(a):
        safe = jnp.clip(cur, 0, a - 1)
        nxt = jnp.take_along_axis(cols, safe, axis=0) if cols.ndim > 1 else cols[safe]
        cur = jnp.where(cur >= a, cur, nxt)
    own = jnp.arange(a).reshape((a,) + (1,) * (cols.ndim - 1))
    return (cur >= a).all(axis=0) & (cols != own).all(axis=0)


def check_leaders(leader, n_agents: int, n_goals: int) -> np.ndarray:
    """Validate one assignment (NumPy); raise `LfgError` naming the problem."""
    lead = np.asarray(leader)
    if lead.shape != (n_agents,):
        raise LfgError("leader", f"expected shape ({n_agents},), got {lead.shape}")
    n = n_agents + n_goals
    if not np.issubdtype(lead.dtype, np.integer) or (lead < 0).any() or (lead >= n).any():
        raise LfgError("leader", f"leader indices must be integers in 0..{n - 1}, got {lead}")
    if (lead == np.arange(n_agents)).any():
        raise LfgError("leader", f"an agent cannot lead itself: {lead.tolist()}")
    for i in range(n_agents):
        seen, cur = set(), i
        while cur < n_agents:
            if cur in seen:
                raise LfgError(
                    "leader",
                    f"cyclic leader assignment {lead.tolist()}: every chain must end at a goal",
                )
            seen.add(cur)
            cur = int(lead[cur])
    return lead.astype(np.int32)


def enumerate_leader_configs(n_agents: int, n_goals: int) -> np.ndarray:
    """(C, A) int32: every valid assignment, in lexicographic order.

    C = M (A + M)^(A - 1) (rooted forests on A labelled agents hung on M goals).
    """
    if n_agents > 6:
        raise LfgError("players", "enumeration is for at most 6 agents; sample instead")
    n = n_agents + n_goals
    choices = [[c for c in range(n) if c != i] for i in range(n_agents)]
    out = []
    for combo in itertools.product(*choices):
        cur_ok = True
        for i in range(n_agents):
            seen, cur = set(), i
            while cur < n_agents:
                if cur in seen:
                    cur_ok = False
                    break
                seen.add(cur)
                cur = combo[cur]
            if not cur_ok:
                break
        if cur_ok:
            out.append(combo)
    return np.asarray(out, np.int32).reshape(-1, n_agents)


@partial(jax.jit, static_argnums=(1, 2, 3))
def sample_leaders(key: jax.Array, n_agents: int, n_goals: int, n_games: int) -> jax.Array:
    """(A, n_games) int32 assignments drawn uniformly from all valid ones (rejection)."""
    n = n_agents + n_goals

    def one(k):
        def draw(k):
            # Each agent draws uniformly among the other n - 1 columns.
            r = jax.random.randint(k, (n_agents,), 0, n - 1)
            return jnp.where(r >= jnp.arange(n_agents), r + 1, r).astype(jnp.int32)

        def cond(c):
            return ~is_acyclic(c[1], n_agents)

        def body(c):
            k, _ = c
            k, sub = jax.random.split(k)
            return k, draw(sub)

        k, sub = jax.random.split(k)
        return jax.lax.while_loop(cond, body, (k, draw(sub)))[1]

    return jax.vmap(one)(jax.random.split(key, n_games)).T


def balanced_leaders(key: jax.Array, n_agents: int, n_goals: int, n_games: int) -> np.ndarray:
    """(A, n_games) int32: every valid configuration equally often (paper Sec. III-A).

    Game g gets configuration (g mod C) of `enumerate_leader_configs`, and the games are
    then shuffled with `key`, so any prefix of C * k games is exactly balanced.
    """
    configs = enumerate_leader_configs(n_agents, n_goals)
    idx = np.arange(n_games) % len(configs)
    perm = np.asarray(jax.random.permutation(key, n_games))
    return configs[idx[perm]].T.copy()
