"""Synthetic assigned-leader games (paper Sec. III-A "Implementation Details")."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

import lfg
from lfg.data.dataset import Dataset
from lfg.errors import LfgError, check_int
from lfg.game.config import GameConfig
from lfg.game.core import reset
from lfg.game.rollout import Trajectory, play
from lfg.game.state import batch_last
from lfg.humans.assigned import AssignedLeaderHumans, AssignedState
from lfg.humans.leaders import balanced_leaders, sample_leaders

# Up to this many players every leader configuration is represented equally.
BALANCED_MAX_PLAYERS = 3


def trajectory_to_dataset(
    tr: Trajectory,
    goal_pos: np.ndarray,
    config: GameConfig,
    game_ids: np.ndarray,
    meta: dict[str, Any],
) -> Dataset:
    """Convert a batch-last `Trajectory` (one trailing batch axis) to a `Dataset`.

    goal_pos: (M, 2, B) goal positions of the batch.
    """
    pos = np.moveaxis(np.asarray(tr.agent_pos), -1, 0)  # (B, R, A, 2)
    n_games, n_rec, n_agents = pos.shape[:3]
    is_robot = np.zeros(n_agents, bool)
    if config.has_robot:
        is_robot[config.robot_index] = True
    return Dataset(
        agent_pos=pos.astype(np.float32),
        agent_present=np.ones((n_games, n_rec, n_agents), bool),
        goal_pos=np.moveaxis(np.asarray(goal_pos), -1, 0).astype(np.float32),
        goal_alive=np.moveaxis(np.asarray(tr.goal_alive), -1, 0),
        leader=np.moveaxis(np.asarray(tr.leader), -1, 0).astype(np.int16),
        action=np.moveaxis(np.asarray(tr.action), -1, 0).astype(np.int8),
        length=np.asarray(tr.length, np.int32),
        game_id=np.asarray(game_ids, np.int64),
        is_robot=is_robot,
        meta=meta,
    )


def concat_datasets(parts: list[Dataset]) -> Dataset:
    """Stack datasets of the same size along games (pads time with the last state)."""
    if not parts:
        raise LfgError("datasets", "nothing to concatenate")
    t = max(p.n_steps for p in parts)

    def pad(a: np.ndarray) -> np.ndarray:
        extra = t - a.shape[1]
        if extra == 0:
            return a
        return np.concatenate([a, np.repeat(a[:, -1:], extra, axis=1)], axis=1)

    return Dataset(
        agent_pos=np.concatenate([pad(p.agent_pos) for p in parts]),
        agent_present=np.concatenate([pad(p.agent_present) for p in parts]),
        goal_pos=np.concatenate([p.goal_pos for p in parts]),
        goal_alive=np.concatenate([pad(p.goal_alive) for p in parts]),
        leader=np.concatenate([pad(p.leader) for p in parts]),
        action=np.concatenate(
            [
                np.concatenate(
                    [p.action, np.full((p.n_games, t - p.n_steps, p.n_agents), -1, np.int8)], axis=1
                )
                for p in parts
            ]
        ),
        length=np.concatenate([p.length for p in parts]),
        game_id=np.concatenate([p.game_id for p in parts]),
        is_robot=parts[0].is_robot,
        meta=parts[0].meta,
    )


def simulate_dataset(
    n_players: int,
    n_goals: int,
    n_games: int,
    seed: int,
    *,
    config: GameConfig | None = None,
    humans: AssignedLeaderHumans | None = None,
    balanced: bool | None = None,
    batch: int = 4096,
    progress: bool = False,
) -> Dataset:
    """Simulate `n_games` assigned-leader games with random starts and leaders.

    Game g depends only on (seed, g): its start from `fold_in(key(seed), g)`. Leaders are
    balanced over all configurations for <= 3 players (paper: "equally representing" them)
    and uniform over valid structures otherwise (`balanced` overrides).

    Args:
        config: game rules; default `GameConfig(n_humans=n_players, n_goals=n_goals)`
            (capture needs every agent, first capture ends the game, 1000-step limit).
        humans: the assigned-leader model; default `AssignedLeaderHumans()`.
        batch: games simulated per jitted batch (memory ~ 16 kB x players per game).
    """
    check_int(n_players, "players")
    check_int(n_goals, "goals")
    check_int(n_games, "games")
    if config is None:
        config = GameConfig(n_humans=n_players, n_goals=n_goals)
    elif config.n_humans != n_players or config.n_goals != n_goals or config.has_robot:
        config = replace(
            config, n_humans=n_players, n_goals=n_goals, has_robot=False, capture_count=None
        )
    humans = humans or AssignedLeaderHumans()
    if balanced is None:
        balanced = n_players <= BALANCED_MAX_PLAYERS
    root = jax.random.key(seed)
    k_lead, k_start, k_play = jax.random.split(root, 3)
    if balanced:
        leaders = jnp.asarray(balanced_leaders(k_lead, n_players, n_goals, n_games))
    else:
        leaders = sample_leaders(k_lead, n_players, n_goals, n_games)
    meta = {
        "source": "simulate",
        "package_version": lfg.__version__,
        "seed": seed,
        "balanced": bool(balanced),
        "config": config.to_dict(),
        "humans": {
            "model": type(humans).__name__,
            "field": vars(humans.field),
            "noise": vars(humans.noise),
            "make_way": humans.make_way,
        },
    }
    parts = []
    bar = tqdm(total=n_games, desc="simulate", unit="game", disable=not progress)
    for lo in range(0, n_games, batch):
        ids = np.arange(lo, min(lo + batch, n_games))
        keys = jax.vmap(lambda g: jax.random.fold_in(k_start, g))(jnp.asarray(ids))
        state = batch_last(jax.vmap(lambda k: reset(k, config))(keys))
        tr = play(
            jax.random.fold_in(k_play, lo),
            state,
            config,
            humans,
            hstate=AssignedState(leaders[:, ids]),
        )
        parts.append(trajectory_to_dataset(tr, state.goal_pos, config, ids, meta))
        bar.update(len(ids))
    bar.close()
    return parts[0] if len(parts) == 1 else concat_datasets(parts)
