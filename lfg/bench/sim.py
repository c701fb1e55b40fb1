"""Simulator throughput: agent-steps per second of the batched game (and of other MPEs)."""

from __future__ import annotations

import importlib
import importlib.metadata
import time
from dataclasses import replace
from functools import partial
from typing import Any

import jax
import numpy as np

from lfg.game.config import GameConfig
from lfg.game.core import reset_batch
from lfg.game.team import team_step
from lfg.humans.assigned import AssignedLeaderHumans, AssignedState
from lfg.humans.leaders import sample_leaders


@partial(jax.jit, static_argnums=(3, 4, 5))
def _run(key, state, hstate, humans, config, n_steps):
    # The team step of every rollout, memory carried: a bench that dropped the humans'
    # memory let XLA skip computing it, and measured a cheaper step than any rollout runs.
    def one(carry, _):
        state, hstate, key = carry
        ts = team_step(key, state, hstate, None, humans, None, config)
        live = (~state.done).sum()
        return (ts.state, ts.hstate, ts.key), live

    (state, _, _), live = jax.lax.scan(one, (state, hstate, key), None, length=n_steps)
    return state, live.sum()


def bench_lfg(
    batch_sizes: tuple[int, ...] = (1, 64, 1024, 8192),
    n_agents: int = 6,
    n_goals: int = 4,
    n_steps: int = 1000,
    repeats: int = 3,
    seed: int = 0,
    body_radii: tuple[float | None, ...] = (None,),
) -> list[dict[str, Any]]:
    """Agent-steps/s of assigned-leader games, batch axis last, compile time excluded.

    Only steps of games still running count (a finished game is frozen but still costs).
    body_radii: the game's `body_radius` of each set of rows (None: the game's default);
    0 plays point agents, as the paper's are (no body rule, no sidestepping).
    """
    base = GameConfig(n_humans=n_agents, n_goals=n_goals, max_steps=10**9)
    rows = []
    for radius in body_radii:
        config = base if radius is None else replace(base, body_radius=float(radius))
        rows += _bench_config(config, batch_sizes, n_steps, repeats, seed)
    return rows


def _bench_config(
    config: GameConfig, batch_sizes: tuple[int, ...], n_steps: int, repeats: int, seed: int
) -> list[dict[str, Any]]:
    n_agents, n_goals = config.n_humans, config.n_goals
    humans = AssignedLeaderHumans()
    rows = []
    for b in batch_sizes:
        key = jax.random.key(seed)
        state = reset_batch(key, config, b)
        lead = sample_leaders(jax.random.fold_in(key, 1), n_agents, n_goals, b)
        hstate = AssignedState(lead)
        out = _run(key, state, hstate, humans, config, n_steps)  # compile
        jax.block_until_ready(out)
        best = np.inf
        live = 0
        for _ in range(repeats):
            t0 = time.perf_counter()
            _, live = jax.block_until_ready(_run(key, state, hstate, humans, config, n_steps))
            best = min(best, time.perf_counter() - t0)
        rows.append(
            {
                "simulator": "lfg",
                "batch": b,
                "agents": n_agents,
                "body_radius": config.body_radius,
                "agent_steps_per_s": float(live) * n_agents / best,
                "game_steps_per_s": float(live) / best,
            }
        )
    return rows


# mpe2 1.2 renamed simple_tag_v3 to simple_tag_v4 (same environment, same arguments).
MPE2_SIMPLE_TAG_MODULES = ("simple_tag_v4", "simple_tag_v3")


def mpe2_simple_tag() -> tuple[str, Any]:
    """(module name, module) of the newest `simple_tag_vN` that the installed mpe2 has.

    Raises ModuleNotFoundError with name "mpe2" when mpe2 is not installed, any other import
    error of mpe2 (a missing dependency, a broken install) as it is, and ImportError when
    mpe2 has none of MPE2_SIMPLE_TAG_MODULES.
    """
    importlib.import_module("mpe2")
    for name in MPE2_SIMPLE_TAG_MODULES:
        try:
            return name, importlib.import_module(f"mpe2.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"mpe2.{name}":
                raise
    raise ImportError(
        f"mpe2 {_version('mpe2')} has none of {', '.join(MPE2_SIMPLE_TAG_MODULES)}; "
        "pip install 'lfg[bench]' for a supported version",
        name="mpe2",
    )


def _version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "(version unknown)"


def bench_mpe2(n_adversaries: int = 3, n_good: int = 3, n_steps: int = 2000) -> dict[str, Any]:
    """mpe2's simple_tag (PettingZoo family, NumPy) with random actions: agent-steps/s."""
    module, simple_tag = mpe2_simple_tag()
    env = simple_tag.parallel_env(
        num_good=n_good, num_adversaries=n_adversaries, num_obstacles=0, max_cycles=10**9
    )
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    agents = list(env.agents)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        env.step({a: int(rng.integers(5)) for a in agents})
    dt = time.perf_counter() - t0
    n = len(agents)
    return {
        "simulator": f"mpe2 {module}",
        "module": f"mpe2.{module}",
        "version": _version("mpe2"),
        "batch": 1,
        "agents": n,
        "agent_steps_per_s": n_steps * n / dt,
        "game_steps_per_s": n_steps / dt,
    }


def bench_jaxmarl(
    batch_sizes: tuple[int, ...] = (1, 64, 1024, 8192),
    n_adversaries: int = 3,
    n_good: int = 3,
    n_steps: int = 1000,
) -> list[dict[str, Any]]:
    """JaxMARL's MPE simple_tag, vmapped over games with random actions: agent-steps/s."""
    import jaxmarl

    env = jaxmarl.make(
        "MPE_simple_tag_v3",
        num_good_agents=n_good,
        num_adversaries=n_adversaries,
        num_obs=0,
        max_steps=10**9,
    )
    rows = []
    for b in batch_sizes:
        keys = jax.random.split(jax.random.key(0), b)
        _, states = jax.vmap(env.reset)(keys)

        @jax.jit
        def run(key, states, b=b):
            def one(carry, _):
                states, key = carry
                key, k1, k2 = jax.random.split(key, 3)
                acts = {
                    a: jax.random.randint(jax.random.fold_in(k1, i), (b,), 0, 5)
                    for i, a in enumerate(env.agents)
                }
                ks = jax.random.split(k2, b)
                _, states, _, _, _ = jax.vmap(env.step)(ks, states, acts)
                return (states, key), None

            (states, _), _ = jax.lax.scan(one, (states, key), None, length=n_steps)
            return states

        jax.block_until_ready(run(jax.random.key(1), states))
        t0 = time.perf_counter()
        jax.block_until_ready(run(jax.random.key(2), states))
        dt = time.perf_counter() - t0
        n = len(env.agents)
        rows.append(
            {
                "simulator": "jaxmarl simple_tag",
                "batch": b,
                "agents": n,
                "agent_steps_per_s": b * n_steps * n / dt,
                "game_steps_per_s": b * n_steps / dt,
            }
        )
    return rows


def import_skip_reason(package: str, e: ImportError) -> str:
    """Why a simulator was skipped: "not installed" only when `package` itself is missing."""
    if isinstance(e, ModuleNotFoundError) and e.name == package:
        return f"not installed ({package}); pip install 'lfg[bench]'"
    return f"import failed: {type(e).__name__}: {e}"


def bench_sim(include_others: bool = True, **kw: Any) -> list[dict[str, Any]]:
    """lfg's figures and, when the optional `bench` extra is installed, mpe2's and JaxMARL's."""
    rows = bench_lfg(**kw)
    if include_others:
        for fn in (bench_mpe2, bench_jaxmarl):
            name = fn.__name__.removeprefix("bench_")
            try:
                r = fn()
            except ImportError as e:
                rows.append({"simulator": name, "skipped": import_skip_reason(name, e)})
                continue
            rows.extend(r if isinstance(r, list) else [r])
    return rows
