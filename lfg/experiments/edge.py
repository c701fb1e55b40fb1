"""The edge task (paper Sec. V-A, Fig. 7): can the robot become a human's leader?

One human, predisposed to a goal (theta_g = 0.6, theta_c = 0.4, a fixed target goal), and
the robot, in a game that never ends by capture. The robot maximises w_{i,r} (Eq. 3); we
record the model's w_{i,r} at every step and compare with a random robot on the same games.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from lfg.data.simulate import trajectory_to_dataset
from lfg.game.config import GameConfig
from lfg.game.core import reset_batch
from lfg.game.rollout import play
from lfg.humans.presets import HumanPreset, edge_humans, load_humans
from lfg.planning.branch import branch_robots
from lfg.planning.registry import make_policy, policy_spec
from lfg.planning.task import TaskSpec


@dataclass(frozen=True)
class EdgeResult:
    """w_ir: (n_tasks, T) the model's score that the human follows the robot, per step."""

    w_ir: np.ndarray
    smoothed: np.ndarray

    @property
    def mean(self) -> float:
        return float(self.w_ir.mean())


def edge_config(n_goals: int = 2, steps: int = 1000) -> GameConfig:
    """One human and the robot; capture needs two humans, so no game ends early."""
    return replace(GameConfig.for_task(2, n_goals), capture_count=2, max_steps=steps)


def smooth(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average over the last axis (causal, same length)."""
    c = np.cumsum(np.pad(x, [(0, 0)] * (x.ndim - 1) + [(window, 0)]), axis=-1)
    n = np.minimum(np.arange(1, x.shape[-1] + 1), window)
    return (c[..., window:] - c[..., :-window]) / n


def edge_policies(model: Any, horizon: int, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """The edge task's robots: "LFG" (LFG_edge, Eq. 2/3), "random", then `extra` by name."""
    pols = {
        "LFG": make_policy("LFG_edge", "edge", model, horizon=horizon),
        "random": make_policy("random", "edge"),
    }
    for name in extra:
        # With their own defaults: k = `horizon` would replace LFG_plan_edge's EDGE_PLAN.
        pols[name] = make_policy(name, "edge", model if policy_spec(name).needs_model else None)
    return pols


def run_edge_task(
    model: Any,
    policies: dict[str, Any],
    n_tasks: int = 10,
    seed: int = 0,
    steps: int = 1000,
    n_goals: int = 2,
    window: int = 50,
    humans: HumanPreset | None = None,
) -> dict[str, EdgeResult]:
    """Play each policy on the same `n_tasks` games; score every step with `model`.

    humans: the preset whose human (with a fixed goal) plays; None: `default`.
    """
    preset = load_humans(humans)
    config = preset.game(edge_config(n_goals, steps))
    k_reset, k_play = jax.random.split(jax.random.key(seed))
    state = reset_batch(k_reset, config, n_tasks)
    humans = edge_humans(preset)
    task = TaskSpec("edge", jnp.full((n_tasks,), -1, jnp.int32), jnp.zeros((n_tasks,), jnp.int32))
    out = {}
    # Behind one branch, the game and the humans compile once for every policy.
    robots = dict(zip(policies, branch_robots(list(policies.values())), strict=True))
    for name, policy in robots.items():
        tr = play(k_play, state, config, humans, policy, task=task)
        ds = trajectory_to_dataset(tr, state.goal_pos, config, np.arange(n_tasks), {})
        w = model.scores(ds)  # (n_tasks, T, A, A + M)
        # A copy, not a strided view: NumPy sums a view in another order than the
        # contiguous copy a worker's pickled result arrives as (Fig. 7 differed by ~1e-6
        # between the local and the process backend).
        w_ir = np.ascontiguousarray(w[:, :, 0, config.robot_index])
        out[name] = EdgeResult(w_ir=w_ir, smoothed=smooth(w_ir, window))
    return out
