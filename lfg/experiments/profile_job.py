"""Where one Tables II-IV job's time goes (`lfg bench job`, docs/reproduction.md).

A job plays one policy on the games of one cell (`tasks.run_cell`). Its wall time splits
into Python tracing and lowering, XLA compilation (both once per job) and play. Play is
split per game step by timing each jitted part alone on the cell's shapes, from the start
state: the humans' action, the game step and the robot's decision; an LFG planner's
decision further into the leadership model on the real game (`streaming.step`), the graph
(pruning, goals: the rest of `OnlineGraph.update`), the model on the predicted futures
with the objective (`action_values`: 5 actions x k steps) and the rest (target, chase).
Each part is timed as its own jitted call (with its dispatch, ~0.05 ms), so the parts
can add up to more than a fused step of play; `overhead_ms` (play per step less the
parts) is then negative.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.experiments.compile_clock import compile_seconds, seconds_since


def _per_call(f: Callable, *args: Any, repeats: int) -> float:
    """Seconds per call of the jitted `f(*args)`, compiled first, best of repeats."""
    jax.block_until_ready(f(*args))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def profile_cell_job(
    kind: str = "adversarial",
    n_players: int = 4,
    n_goals: int = 2,
    n_games: int = 50,
    policy: str = "LFG_closest_pursuer",
    seed: int | None = None,
    horizon: int = 20,
    max_steps: int = 1000,
    humans: Any = None,
    repeats: int = 20,
) -> dict[str, Any]:
    """Profile one job of `policy` on one cell (the reproduction's seed by default).

    Returns wall_s (the cold job), trace_s, lower_s, compile_s, play_s (the same games
    replayed with every program compiled), steps (game steps played per game batch), and
    per_step_ms: humans, game, robot and, for an LFG planner, model_game, graph,
    model_predict and robot_rest; overhead_ms is play per step beyond the parts.
    """
    from lfg.experiments.tasks import CellSpec, _playable, initial_conditions, run_cell
    from lfg.game.core import step
    from lfg.humans.presets import load_humans
    from lfg.models import shipped_model_path

    seed = (100 * n_players + n_goals) if seed is None else seed
    cell = CellSpec(kind, n_players, n_goals, n_games, seed, max_steps)
    preset = load_humans(humans)
    (pol,) = _playable(kind, [(policy, None)], str(shipped_model_path("3p")), horizon)

    jax.clear_caches()
    before = compile_seconds()
    t0 = time.perf_counter()
    out = run_cell(cell, {policy: pol}, humans=preset)[policy]
    wall = time.perf_counter() - t0
    compiled = seconds_since(before)
    t0 = time.perf_counter()
    run_cell(cell, {policy: pol}, humans=preset)
    play = time.perf_counter() - t0
    # play() advances every game in chunks of 100 steps until all have ended.
    steps = min(max_steps, -(-int(out.game_time.max()) // 100) * 100)

    config = preset.game(cell.config())
    hm = preset.humans
    state, task, key = initial_conditions(cell)
    # Each part jitted once and used both to get its inputs and to time it: an eager
    # call runs op by op, which on these models costs more than compiling them.
    hstate = eqx.filter_jit(hm.init)(key, state, config)
    rstate = eqx.filter_jit(pol.init)(key, state, config, task)
    humans_act = eqx.filter_jit(lambda k, h, s: hm.act(k, h, s, config))
    robot_act = eqx.filter_jit(lambda k, r, s: pol.act(k, r, s, config))
    acts, _ = humans_act(key, hstate, state)
    ra, _ = robot_act(key, rstate, state)
    all_acts = jnp.concatenate([acts, ra[None]], axis=0)
    ms = {
        "humans": _per_call(humans_act, key, hstate, state, repeats=repeats),
        "game": _per_call(
            eqx.filter_jit(lambda s, a: step(s, a, config)), state, all_acts, repeats=repeats
        ),
        "robot": _per_call(robot_act, key, rstate, state, repeats=repeats),
    }
    if hasattr(pol, "predict_scores"):
        ms.update(_planner_parts(pol, key, rstate, state, config, repeats, robot_act))
    per_step = {k: 1e3 * v for k, v in ms.items()}
    parts = per_step["humans"] + per_step["game"] + per_step["robot"]
    return {
        "kind": kind,
        "n_players": n_players,
        "n_goals": n_goals,
        "n_games": n_games,
        "policy": policy,
        "wall_s": wall,
        **compiled,
        "play_s": play,
        "steps": steps,
        "per_step_ms": per_step,
        "overhead_ms": 1e3 * play / steps - parts,
        "device": jax.devices()[0].device_kind,
    }


def _planner_parts(
    pol: Any,
    key: jax.Array,
    rs: Any,
    state: Any,
    config: Any,
    repeats: int,
    robot_act: Callable,
) -> dict[str, float]:
    """Seconds per decision of an LFG planner's parts (see the module docstring)."""
    from lfg.model import streaming
    from lfg.planning.lfg_policy import batch_first_positions

    pos = batch_first_positions(state)
    alive = jnp.moveaxis(state.goal_alive, -1, 0)
    present = jnp.ones(pos.shape[:2], bool)
    graph = rs.graph
    model_game = _per_call(
        eqx.filter_jit(lambda g, p: streaming.step(g.params, g.stream, p, present, alive)[1]),
        graph,
        pos,
        repeats=repeats,
    )
    graph_update = eqx.filter_jit(lambda g, p: g.update(p, goal_alive=alive))
    update = _per_call(graph_update, graph, pos, repeats=repeats)
    rs = eqx.tree_at(lambda r: r.graph, rs, graph_update(graph, pos))
    target = eqx.filter_jit(pol.choose_target)(rs.graph, pos, config, rs.task)

    def values(r: Any, p: jax.Array) -> jax.Array:
        if hasattr(pol, "action_values"):  # what the planner runs (row-restricted)
            return pol.action_values(r, p, alive, target, config)
        w = pol.predict_scores(r, p, alive, config)  # the planner before issue 12
        return pol.objective(w, jnp.broadcast_to(target, w.shape[:2]), r.task, config)

    predict = _per_call(eqx.filter_jit(values), rs, pos, repeats=repeats)
    robot = _per_call(robot_act, key, rs, state, repeats=repeats)
    return {
        "model_game": model_game,
        "graph": max(update - model_game, 0.0),
        "model_predict": predict,  # with the objective
        "robot_rest": max(robot - update - predict, 0.0),
    }
