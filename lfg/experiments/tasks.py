"""The paper's robot experiments (Sec. V): paired runs of robot policies on the same games."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.core import reset_batch
from lfg.game.rollout import Trajectory, play
from lfg.humans.presets import HumanPreset, from_dict, load_humans
from lfg.planning.task import TaskSpec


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

    Returns (state (batch last), task, play_key). g* is uniform over goals per game.
    """
    config = cell.config()
    root = jax.random.key(cell.seed)
    k_reset, k_goal, k_play = jax.random.split(root, 3)
    state = reset_batch(k_reset, config, cell.n_games)
    g_star = jax.random.randint(k_goal, (cell.n_games,), 0, cell.n_goals, jnp.int32)
    none = jnp.full((cell.n_games,), -1, jnp.int32)
    if cell.kind == "cooperative":
        task = TaskSpec("cooperative", g_star, none)
    elif cell.kind == "adversarial":
        task = TaskSpec("adversarial", none, none)
    else:
        raise LfgError("task", f"unknown task {cell.kind!r}; allowed 'adversarial', 'cooperative'")
    return state, task, k_play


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
) -> dict[str, PolicyOutcome]:
    """Play every policy on the same games of `cell`.

    humans: a `HumanPreset` (its humans and body radius), a human model (e.g. `TaskHumans`)
    or None (the `default` preset).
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
    out = {}
    for name, policy in policies.items():
        tr = play(k_play, state, config, humans, policy, task=task)
        captured = np.asarray(tr.final.first_captured)
        success = captured == np.asarray(task.optimal_goal)
        out[name] = PolicyOutcome(
            game_time=np.asarray(tr.final.t),
            success=success & (captured >= 0),
            captured=captured,
            trajectory=tr if keep_trajectories else None,
        )
    return out


@lru_cache(maxsize=4)
def _load(model_path: str) -> Any:
    from lfg.model.checkpoint import load_model

    return load_model(model_path)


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
    """One policy in one cell, by names and plain values only (so it can run as a Ray task).

    humans: a human-model preset as `HumanPreset.to_dict()` (None: `default`); planner:
    extra `LFGPolicy` settings for LFG policies (e.g. {"flat": 0}).
    Returns per-game lists: game_time, success, captured.
    """
    from lfg.planning.registry import MODEL_POLICIES, make_policy

    model = _load(model_path) if policy in MODEL_POLICIES else None
    kw = {"horizon": horizon, **(planner or {})} if model else {}
    pol = make_policy(policy, kind, model, **kw)
    cell = CellSpec(kind, n_players, n_goals, n_games, seed, max_steps)
    preset = from_dict(humans) if humans is not None else load_humans(None)
    o = run_cell(cell, {policy: pol}, humans=preset)[policy]
    # A job's compiled functions are not reused by the next one (other settings): free them,
    # or a long run's many compilations exhaust the process's memory maps.
    jax.clear_caches()
    return {
        "game_time": o.game_time.tolist(),
        "success": o.success.tolist(),
        "captured": o.captured.tolist(),
    }
