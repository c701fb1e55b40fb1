"""The dense in-memory form of a set of recorded games (what readers return).

Every producer (simulator, browser game, ETH/UCY importer) writes the same Parquet
schema (see `lfg.data.parquet`); readers return this container of NumPy arrays.
Column convention used across lfg: entity index `k` in [0, n_agents) is an agent,
[n_agents, n_agents + n_goals) is goal `k - n_agents`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfg.errors import LfgError

UNKNOWN_LEADER = -1
# Metadata keys that hold one entry per game (selected with the games). Other keys (e.g.
# `goal_ids`, `offset`) describe the whole dataset, even when their length happens to be G.
PER_GAME_META = frozenset(
    {
        "groups",
        "ped_ids",
        "agent_ids",
        "game_t0",
        "times",
        "games",
        "window_start_s",
        "game_params",
        "frame_games",
    }
)


@dataclass(frozen=True)
class Dataset:
    """A batch of games of one size (same number of agents and goals).

    Attributes (G games, T = longest game, A >= 1 agents, M >= 0 goals; imported real
    motion may have no goals):
        agent_pos: (G, T, A, 2) float32, positions; after a game ends, its last position.
        agent_present: (G, T, A) bool, whether the agent is in the scene (real data).
        goal_pos: (G, M, 2) float32, stationary goal positions.
        goal_alive: (G, T, M) bool, False once a goal is captured.
        leader: (G, T, A) int16, ground-truth leader column (agents then goals), or -1.
        action: (G, T, A) int8, action taken at t (0 stay, 1 up, 2 down, 3 left, 4 right), or -1.
        length: (G,) int32, number of recorded timesteps of each game.
        game_id: (G,) int64, the game's id in its source.
        is_robot: (A,) bool, which agents are robots.
        meta: source metadata (config, seed, package version, ...).
    """

    agent_pos: np.ndarray
    agent_present: np.ndarray
    goal_pos: np.ndarray
    goal_alive: np.ndarray
    leader: np.ndarray
    action: np.ndarray
    length: np.ndarray
    game_id: np.ndarray
    is_robot: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_games(self) -> int:
        return int(self.agent_pos.shape[0])

    @property
    def n_steps(self) -> int:
        return int(self.agent_pos.shape[1])

    @property
    def n_agents(self) -> int:
        return int(self.agent_pos.shape[2])

    @property
    def n_goals(self) -> int:
        return int(self.goal_pos.shape[1])

    @property
    def valid(self) -> np.ndarray:
        """(G, T) bool: timestep t is recorded for the game (t < length)."""
        return np.arange(self.n_steps)[None, :] < self.length[:, None]

    def select(self, games: np.ndarray | slice | list[int]) -> Dataset:
        """The sub-dataset of the given game indices (for splits).

        Metadata lists with one entry per game (`PER_GAME_META`: `groups`, `ped_ids`, ...)
        are selected too; every other key is kept as it is.
        """
        idx = np.arange(self.n_games)[games]
        meta = {
            k: [v[i] for i in idx] if k in PER_GAME_META and isinstance(v, list) else v
            for k, v in self.meta.items()
        }
        return Dataset(
            agent_pos=self.agent_pos[idx],
            agent_present=self.agent_present[idx],
            goal_pos=self.goal_pos[idx],
            goal_alive=self.goal_alive[idx],
            leader=self.leader[idx],
            action=self.action[idx],
            length=self.length[idx],
            game_id=self.game_id[idx],
            is_robot=self.is_robot,
            meta=meta,
        )

    def validate(self) -> None:
        """Check shapes, dtypes and values; raise `LfgError` naming the field."""
        g, t, a = self.agent_pos.shape[:3]
        m = self.goal_pos.shape[1]
        shapes = {
            "agent_pos": (g, t, a, 2),
            "agent_present": (g, t, a),
            "goal_pos": (g, m, 2),
            "goal_alive": (g, t, m),
            "leader": (g, t, a),
            "action": (g, t, a),
            "length": (g,),
            "game_id": (g,),
            "is_robot": (a,),
        }
        for name, shape in shapes.items():
            got = getattr(self, name).shape
            if got != shape:
                raise LfgError(name, f"expected shape {shape}, got {got}")
        if g == 0:
            raise LfgError("games", "the dataset is empty (0 games)")
        if a < 1:
            raise LfgError("n_agents", "need at least 1 agent")
        if m < 0:
            raise LfgError("n_goals", f"need 0 or more goals, got {m}")
        valid = self.valid
        present = self.agent_present & valid[:, :, None]
        if not np.isfinite(self.agent_pos[present]).all():
            raise LfgError("agent_pos", "contains NaN or infinite positions")
        if not np.isfinite(self.goal_pos).all():
            raise LfgError("goal_pos", "contains NaN or infinite positions")
        lead = self.leader[valid]
        bad = (lead != UNKNOWN_LEADER) & ((lead < 0) | (lead >= a + m))
        if bad.any():
            raise LfgError(
                "leader", f"leader index out of range; allowed -1 (unknown) or 0..{a + m - 1}"
            )
        if (self.length < 1).any() or (self.length > t).any():
            raise LfgError("length", f"each game length must be in 1..{t}")
