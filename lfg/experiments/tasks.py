"""The paper's robot experiments (Sec. V): paired runs of robot policies on the same games."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.lanes import LANES, lane_period, play_lanes, play_sweep_lanes
from lfg.game.params import stack_settings, structure
from lfg.game.rollout import Trajectory, play, play_sweep
from lfg.game.task import TaskSpec, draw_games
from lfg.humans.presets import HumanPreset, from_dict, load_humans

# `run_cell` plays in `lfg.game.lanes.LANES` lanes the cells of at least LANE_GAMES x LANES
# games: a whole job (compilation included) on a 100-game cooperative cell was 17-26 %
# faster in 30 lanes, on 50- and 60-game cells 8-15 % slower (a lane step costs more than
# its share of a batch step at these sizes, and fewer games wait), docs/reproduction.md.
LANE_GAMES = 3


@dataclass(frozen=True)
class CellSpec:
    """One cell of a table: a task with n players (robot included) and m goals."""

    kind: str
    n_players: int
    n_goals: int
    n_games: int
    seed: int
    max_steps: int = 1000

    def config(self) -> GameConfig:
        return GameConfig.for_task(self.n_players, self.n_goals, max_steps=self.max_steps)


def initial_conditions(cell: CellSpec) -> tuple[Any, TaskSpec, jax.Array]:
    """The start states, task and play key shared by every policy of a cell (paired seeds).

    Returns (state (batch last), task, play_key): `lfg.game.task.draw_games` from
    `jax.random.key(cell.seed)`, so g* is uniform over goals per game.
    """
    config = cell.config()
    if cell.kind not in ("adversarial", "cooperative"):
        raise LfgError("task", f"unknown task {cell.kind!r}; allowed 'adversarial', 'cooperative'")
    return draw_games(jax.random.key(cell.seed), config, cell.kind, cell.n_games)


@dataclass(frozen=True)
class PolicyOutcome:
    """Per-game results of one policy in one cell (arrays of shape (n_games,))."""

    game_time: np.ndarray
    success: np.ndarray
    captured: np.ndarray
    trajectory: Trajectory | None = None


def run_cell(
    cell: CellSpec,
    policies: dict[str, Any],
    humans: Any | None = None,
    keep_trajectories: bool = False,
    lanes: int | None = LANES,
) -> dict[str, PolicyOutcome]:
    """Play every policy on the same games of `cell`.

    humans: a `HumanPreset` (its humans and body radius), a human model (e.g. `TaskHumans`)
    or None (the `default` preset). lanes: games in play at once where the humans and the
    policy allow it, the cell has at least `LANE_GAMES` times as many games and no
    trajectories are kept (`lfg.game.lanes`: the same outcomes, the finished games' steps
    not computed); None: every game to the end of the longest.
    game_time: steps until the game ended (1000 = time limit). success: the captured goal is
    g* (cooperative only). captured: index of the first captured goal, -1 if none.
    """
    if not policies:
        raise LfgError("policies", "give at least one policy")
    config = cell.config()
    if humans is None or isinstance(humans, HumanPreset):
        preset = load_humans(humans)
        humans, config = preset.humans, preset.game(config)
    state, task, k_play = initial_conditions(cell)
    laned = lanes and cell.n_games >= LANE_GAMES * lanes and not keep_trajectories
    out = {}
    for name, policy in policies.items():
        if laned and lane_period(humans, policy) is not None:
            tr = None
            final = play_lanes(k_play, state, config, humans, policy, task=task, lanes=lanes)
        else:
            tr = play(k_play, state, config, humans, policy, task=task)
            final = tr.final
        captured = np.asarray(final.first_captured)
        success = captured == np.asarray(task.optimal_goal)
        out[name] = PolicyOutcome(
            game_time=np.asarray(final.t),
            success=success & (captured >= 0),
            captured=captured,
            trajectory=tr if keep_trajectories else None,
        )
    return out


def run_cell_sweep(
    cell: CellSpec,
    policies: dict[str, Any],
    presets: list[HumanPreset],
    lanes: int | None = LANES,
) -> list[dict[str, PolicyOutcome]]:
    """Every policy on the same games of `cell` under each preset of a sweep, each policy
    in one compiled program for all presets (`lfg.game.rollout.play_sweep`).

    presets: human models of one structure (only their numbers differ) whose games have
    one structure too: their body radii may differ, but all are 0 (bodies off) or none
    is. lanes: at most this many lanes per preset (`lfg.game.lanes.play_sweep_lanes`:
    the same outcomes), and at most one per `LANE_GAMES` games; a cell of fewer than two
    lanes' games, models that cannot play in lanes, or None play every game to the end
    of the longest. Returns, per preset in order, what `run_cell` returns.
    """
    if not policies:
        raise LfgError("policies", "give at least one policy")
    if not presets:
        raise LfgError("humans", "a sweep needs at least one preset")
    configs = [p.game(cell.config()) for p in presets]
    if len({structure(c) for c in configs}) != 1:
        radii = sorted({c.body_radius for c in configs})
        raise LfgError(
            "body_radius",
            f"a sweep's games have bodies or none; got radii {radii} (0 turns bodies off)",
        )
    config = configs[0] if len(set(configs)) == 1 else stack_settings(configs)
    stack = stack_settings([p.humans for p in presets])
    state, task, k_play = initial_conditions(cell)
    out: list[dict[str, PolicyOutcome]] = [{} for _ in presets]
    # Unlike a lone cell's, a sweep's games gain from lanes at 60 games a point: 4.4 x in
    # 20 lanes (docs/reproduction.md), so a sweep fills lanes of LANE_GAMES games each.
    n_lanes = min(lanes, cell.n_games // LANE_GAMES) if lanes else 0
    for name, policy in policies.items():
        if n_lanes >= 2 and lane_period(stack, policy) is not None:
            final = play_sweep_lanes(k_play, state, config, stack, policy, task=task, lanes=n_lanes)
        else:
            final = play_sweep(k_play, state, config, stack, policy, task=task)
        captured = np.asarray(final.first_captured)
        for k in range(len(presets)):
            out[k][name] = PolicyOutcome(
                game_time=np.asarray(final.t[k]),
                success=(captured[k] == np.asarray(task.optimal_goal)) & (captured[k] >= 0),
                captured=captured[k],
            )
    return out


@lru_cache(maxsize=4)
def _load(model_path: str) -> Any:
    from lfg.model.checkpoint import load_model

    return load_model(model_path)


def _playable(
    kind: str,
    policies: list[tuple[str, dict[str, Any] | None]],
    model_path: str | None,
    horizon: int,
) -> list[Any]:
    """The policies of one job, with policies that can share one compilation grouped.

    Simple baselines go behind one `SwitchRobot` (all computed, one chosen); the others
    (the planners and `lead_from_ahead`) behind one `BranchRobot` (only the chosen one
    computed), with one slot per compiled structure: the paper's LFG rows differ only in
    traced fields (target, flat, no_followers) and share one.
    Returns one policy object per entry, in order.
    """
    from lfg.planning.branch import branch_robots
    from lfg.planning.registry import make_policy, policy_spec
    from lfg.planning.switch import SwitchRobot

    specs = {name: policy_spec(name) for name, _ in policies}
    simple = tuple(dict.fromkeys(n for n, _ in policies if specs[n].switchable))
    for name, planner in policies:
        if specs[name].switchable and planner:
            raise LfgError("planner", f"policy {name!r} takes no planner settings")
    switch = SwitchRobot(tuple(make_policy(n, kind) for n in simple)) if simple else None
    out = []
    for name, planner in policies:
        if specs[name].switchable:
            out.append(eqx.tree_at(lambda r: r.choice, switch, jnp.int32(simple.index(name))))
        elif specs[name].needs_model:
            model = _load(model_path) if model_path else None
            # The planner's own horizon (with its segments) wins over the cell's k.
            out.append(make_policy(name, kind, model, **{"horizon": horizon, **(planner or {})}))
        else:
            out.append(make_policy(name, kind, **(planner or {})))
    rest = [i for i, (name, _) in enumerate(policies) if not specs[name].switchable]
    for i, robot in zip(rest, branch_robots([out[i] for i in rest]), strict=True):
        out[i] = robot
    return out


def run_cell_job(
    kind: str,
    n_players: int,
    n_goals: int,
    n_games: int,
    seed: int,
    policies: list[tuple[str, dict[str, Any] | None]],
    model_path: str | None,
    horizon: int = 20,
    max_steps: int = 1000,
    humans: dict[str, Any] | None = None,
) -> list[dict[str, list]]:
    """Several policies on the same games of one cell, by names and plain values only.

    policies: (policy name, extra `LFGPolicy` settings or None) pairs; humans: a preset as
    `HumanPreset.to_dict()` (None: `default`). One job compiles the game once for all its
    simple baselines and once for all its LFG policies, so grouping a cell's policies in one
    job saves most of the compile time (it dominates a cell at the paper's sizes).
    Returns per-game lists (game_time, success, captured) for each policy, in order.
    """
    cell = CellSpec(kind, n_players, n_goals, n_games, seed, max_steps)
    preset = from_dict(humans) if humans is not None else load_humans(None)
    playable = _playable(kind, policies, model_path, horizon)
    outs = run_cell(cell, dict(enumerate(playable)), humans=preset)
    # A job's compiled functions are not reused by the next one (other shapes or settings):
    # free them, or a long run's many compilations exhaust the process's memory maps.
    jax.clear_caches()
    return [_lists(o) for o in outs.values()]


def run_sweep_job(
    kind: str,
    n_players: int,
    n_goals: int,
    n_games: int,
    seed: int,
    policies: list[tuple[str, dict[str, Any] | None]],
    model_path: str | None,
    horizon: int,
    max_steps: int,
    sweep: list[dict[str, Any]],
) -> list[list[dict[str, list]]]:
    """`run_cell_job` under each preset of a sweep (`HumanPreset.to_dict()`s of one
    structure and body radius), each policy compiled once for all of them.

    Returns, per preset in order, what `run_cell_job` returns for it.
    """
    cell = CellSpec(kind, n_players, n_goals, n_games, seed, max_steps)
    playable = _playable(kind, policies, model_path, horizon)
    outs = run_cell_sweep(cell, dict(enumerate(playable)), [from_dict(h) for h in sweep])
    jax.clear_caches()  # as `run_cell_job`
    return [[_lists(o) for o in out.values()] for out in outs]


def _lists(o: PolicyOutcome) -> dict[str, list]:
    return {
        "game_time": o.game_time.tolist(),
        "success": o.success.tolist(),
        "captured": o.captured.tolist(),
    }


def run_policy_job(
    kind: str,
    n_players: int,
    n_goals: int,
    n_games: int,
    seed: int,
    policy: str,
    model_path: str | None,
    horizon: int = 20,
    max_steps: int = 1000,
    humans: dict[str, Any] | None = None,
    planner: dict[str, Any] | None = None,
) -> dict[str, list]:
    """One policy in one cell (`run_cell_job` with one policy)."""
    return run_cell_job(
        kind,
        n_players,
        n_goals,
        n_games,
        seed,
        [(policy, planner)],
        model_path,
        horizon,
        max_steps,
        humans,
    )[0]


def group_runs(
    runs: list[tuple],
    model_path: str | None,
    horizon: int,
    max_steps: int,
    humans: dict[str, Any] | None,
) -> tuple[list[tuple], list[list[int]]]:
    """Group single-policy runs into `run_cell_job` argument tuples.

    runs: (kind, n_players, n_goals, n_games, seed, policy, planner or None) tuples. Runs on
    the same games share a job per family of policies that share a compilation: one for the
    simple baselines (a `SwitchRobot`), one for the others (a `BranchRobot`: the game and
    the humans compile once for the planners and `lead_from_ahead`), so a pool's workers
    can share a cell.
    Returns the jobs, LFG jobs first (the longest first, for a pool of workers), and for each
    job the indices of the runs it answers.
    """
    from lfg.planning.registry import policy_spec

    groups: dict[tuple, list[int]] = {}
    for i, (kind, n, m, games, seed, policy, _planner) in enumerate(runs):
        spec = policy_spec(policy)
        family = "" if spec.switchable else "branch"
        groups.setdefault((family, kind, n, m, games, seed), []).append(i)
    order = sorted(groups, key=lambda g: (not g[0], -g[2] * g[4], g[0]))
    jobs = [
        (
            *g[1:],
            [(runs[i][5], runs[i][6]) for i in groups[g]],
            model_path,
            horizon,
            max_steps,
            humans,
        )
        for g in order
    ]
    return jobs, [groups[g] for g in order]


def ungroup(members: list[list[int]], results: list[list[dict]]) -> list[dict]:
    """The per-run results of grouped jobs, in the order of the runs given to `group_runs`."""
    out: dict[int, dict] = {}
    for idx, res in zip(members, results, strict=True):
        out.update(zip(idx, res, strict=True))
    return [out[i] for i in range(len(out))]
