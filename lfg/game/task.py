"""What a robot is asked to do in a game (paper Sec. V), as a pytree the policies read.

It sits in `lfg.game` (below the humans, the planners and the experiments) because
`lfg.game.rollout.play` hands it to a robot policy, and every layer that starts games with
a task (the experiments, `lfg bench plan`, the web server) draws it the same way here.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError, check_int
from lfg.game.config import GameConfig
from lfg.game.core import reset_batch
from lfg.game.state import GameState

TASK_KINDS = ("free", "edge", "adversarial", "cooperative")


class TaskSpec(eqx.Module):
    """The robot's task in each game of a batch.

    Attributes (*B batch axes):
        kind: "free", "edge", "adversarial" or "cooperative" (static).
        optimal_goal: (*B) int32 goal g* known only to the robot (cooperative), else -1.
        target_human: (*B) int32 human the robot should lead (edge task), else -1.
    """

    kind: str = eqx.field(static=True)
    optimal_goal: jax.Array
    target_human: jax.Array


def free_task(batch_shape: tuple[int, ...] = ()) -> TaskSpec:
    """No task: for policies that ignore it."""
    none = jnp.full(batch_shape, -1, jnp.int32)
    return TaskSpec("free", none, none)


def draw_task(key: jax.Array, kind: str, n_games: int, n_goals: int, n_humans: int) -> TaskSpec:
    """The robot's task in each of `n_games` games, drawn at random (batch axis (n_games,)).

    Args:
        key: a JAX PRNG key; only "cooperative" and "edge" use it.
        kind: one of `TASK_KINDS`.
        n_games: games in the batch (>= 1); every leaf has shape (n_games,).
        n_goals: goals per game (used by "cooperative").
        n_humans: humans per game, the robot not counted (used by "edge").
    Returns a `TaskSpec` of int32 arrays (n_games,):
        "cooperative": optimal_goal g* = `jax.random.randint(key, (n_games,), 0, n_goals)`
            (uniform over goals, one per game), target_human -1;
        "edge": target_human = `jax.random.randint(key, (n_games,), 0, n_humans)`,
            optimal_goal -1;
        "adversarial", "free": both -1.
    Raises `LfgError` for an unknown kind or a bad count.
    """
    if kind not in TASK_KINDS:
        raise LfgError("task", f"unknown task {kind!r}; allowed {list(TASK_KINDS)}")
    n_games = check_int(n_games, "n_games")
    none = jnp.full((n_games,), -1, jnp.int32)
    if kind == "cooperative":
        n_goals = check_int(n_goals, "n_goals")
        return TaskSpec(kind, jax.random.randint(key, (n_games,), 0, n_goals, jnp.int32), none)
    if kind == "edge":
        n_humans = check_int(n_humans, "n_humans")
        return TaskSpec(kind, none, jax.random.randint(key, (n_games,), 0, n_humans, jnp.int32))
    return TaskSpec(kind, none, none)


def draw_games(
    key: jax.Array, config: GameConfig, kind: str, n_games: int
) -> tuple[GameState, TaskSpec, jax.Array]:
    """Start states and task for `n_games` games, and the key to play them with.

    `key` is split into (reset, task, play) keys: the states are `reset_batch(reset key,
    config, n_games)` (batch axis last) and the task `draw_task(task key, kind, n_games,
    config.n_goals, config.n_humans)`. Policies compared on the same games share all three
    (paired seeds: `lfg.experiments.tasks.initial_conditions`, `lfg bench plan`).
    """
    k_reset, k_task, k_play = jax.random.split(key, 3)
    task = draw_task(k_task, kind, n_games, config.n_goals, config.n_humans)
    state = reset_batch(k_reset, config, n_games)
    return state, task, k_play
