"""Speed of the Eq. 2 planner: robot decisions per second for a batch of games."""

from __future__ import annotations

import time
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError, check_int
from lfg.game.actions import N_ACTIONS
from lfg.game.config import GameConfig
from lfg.game.task import draw_games
from lfg.planning.lfg_policy import lfg_pursuer


def bench_plan(
    model: Any,
    batch_games: int = 100,
    n_players: int = 6,
    n_goals: int = 4,
    horizon: int = 20,
    target: str = "influential",
    kind: str = "adversarial",
    repeats: int = 10,
    seed: int = 0,
    policy: str | None = None,
) -> dict[str, Any]:
    """Time one planning decision (all 5 actions x k predicted steps) for every game.

    policy: a registered model policy by name (e.g. "LFG_plan_closest"; None: the Eq. 2
    planner with `target`). A policy that plans only every `replan_every` steps is timed
    over whole cycles of that many consecutive steps (the game clock advances), so its
    decisions_per_s is the robot's actions per second averaged over planning and held
    steps.

    Args:
        model: a `LeadershipModel` or its params (speed does not depend on the weights).
        batch_games: games planned in one call. n_players: robot included.
        horizon: k. target: the planner's target rule. kind: "adversarial" or "cooperative".
        repeats: timed calls after one compiling call.
    Returns decisions_per_s (games planned per second), ms_per_call, compile_s and the
    shapes.
    """
    for name, v, lo in (("batch_games", batch_games, 1), ("repeats", repeats, 1)):
        check_int(v, name, lo)
    if kind not in ("adversarial", "cooperative"):
        raise LfgError("kind", f"must be 'adversarial' or 'cooperative', got {kind!r}")
    if policy is None:
        pol = lfg_pursuer(model, target, kind, horizon=horizon)
    else:
        from lfg.planning.registry import make_policy, policy_spec

        if not policy_spec(policy).needs_model:
            raise LfgError("policy", f"{policy!r} is not a planner (it needs no model)")
        pol = make_policy(policy, kind, model, horizon=horizon)
    cycle = int(getattr(pol, "replan_every", 1) or 1)
    # The games and task of an experiment cell with these sizes (g* uniform per game): the
    # same draw as `lfg.experiments.tasks.initial_conditions` for this seed.
    config = GameConfig.for_task(n_players, n_goals)
    state, task, k_act = draw_games(jax.random.key(seed), config, kind, batch_games)
    rs = pol.init(k_act, state, config, task)

    # One call runs `cycle` consecutive steps (t = 0 .. cycle - 1: one planning step and
    # the held ones); the positions stay, so every cycle costs the same.
    @eqx.filter_jit
    def decide(rs):
        def one(rs, t):
            s = eqx.tree_at(lambda q: q.t, state, jnp.full_like(state.t, t))
            action, rs = pol.act(k_act, rs, s, config)
            return rs, action

        rs, actions = jax.lax.scan(one, rs, jnp.arange(cycle))
        return actions[-1], rs

    t0 = time.perf_counter()
    jax.block_until_ready(decide(rs))
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(repeats):
        action, rs = decide(rs)
    jax.block_until_ready(action)
    dt = (time.perf_counter() - t0) / repeats
    return {
        "policy": policy or f"LFG ({target})",
        "decisions_per_s": batch_games * cycle / dt,
        "steps_per_call": cycle,
        "ms_per_call": dt * 1e3,
        "compile_s": compile_s,
        "batch_games": batch_games,
        "n_players": n_players,
        "n_goals": n_goals,
        "actions": N_ACTIONS,
        "horizon": horizon,
        "device": jax.devices()[0].device_kind,
    }
