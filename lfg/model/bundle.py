"""`LeadershipModel`: a trained model with whole-sequence and streaming scoring."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import jax.numpy as jnp
import numpy as np

from lfg.data.compact import column_invariant
from lfg.data.dataset import UNKNOWN_LEADER, Dataset
from lfg.errors import LfgError, check_int
from lfg.model import streaming
from lfg.model.inference import scores_sampled
from lfg.model.network import ModelConfig, ModelParams
from lfg.model.preprocess import downsample_dataset


@dataclass(frozen=True)
class LeadershipModel:
    """Weights, preprocessing statistics and config of a pairwise leadership model.

    Attributes:
        params: the pytree inference runs on (`ModelParams`: weights, statistics, config).
        info: metadata from the checkpoint (training metrics, package version, ...).
    """

    params: ModelParams
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def config(self) -> ModelConfig:
        return self.params.config

    @column_invariant
    def scores(
        self,
        data: Dataset | None = None,
        *,
        agent_pos: np.ndarray | None = None,
        goal_pos: np.ndarray | None = None,
        agent_present: np.ndarray | None = None,
        goal_alive: np.ndarray | None = None,
        length: np.ndarray | None = None,
        every_step: bool = True,
        chunk: int = 256,
    ) -> np.ndarray:
        """Leadership scores of every follower over whole games.

        Pass a `Dataset`, or arrays: agent_pos (G, T, A, 2), goal_pos (G, M, 2), and
        optionally agent_present (G, T, A), goal_alive (G, T, M), length (G,).

        Returns w (G, T, A, A + M) float32 when `every_step` (the score at raw step t uses
        observations up to t: the last down-sampled one at or before t, exactly what
        streaming gives), else (G, S, A, A + M) at observations 0, k, 2k, ...
        w[..., i, i] = 0; rows sum to 1 over present agents and live goals; rows after a
        game's `length` are all zeros (nothing is observed there).
        """
        ds = (
            data
            if data is not None
            else _arrays_to_dataset(agent_pos, goal_pos, agent_present, goal_alive, length)
        )
        if not isinstance(ds, Dataset):
            raise LfgError("data", f"expected a Dataset, got {type(ds).__name__}")
        k = self.config.downsample
        w = scores_sampled(self.params, downsample_dataset(ds, k), chunk=chunk)
        if not every_step:
            return w
        return w[:, np.arange(ds.n_steps) // k]

    def init_stream(self, goal_pos: np.ndarray, n_agents: int) -> streaming.StreamState:
        """Streaming state for G games: goal_pos (G, M, 2), `n_agents` agents each."""
        gp = np.asarray(goal_pos, np.float32)
        if gp.ndim != 3 or gp.shape[-1] != 2:
            raise LfgError("goal_pos", f"expected shape (G, M >= 0, 2), got {gp.shape}")
        if not np.isfinite(gp).all():
            raise LfgError("goal_pos", "contains NaN or infinite positions")
        check_int(n_agents, "n_agents")
        return streaming.init_stream(self.params, jnp.asarray(gp), n_agents)

    def step_stream(
        self,
        state: streaming.StreamState,
        agent_pos,
        agent_present=None,
        goal_alive=None,
    ):
        """Consume one raw game step of every game: agent_pos (G, A, 2), agent_present
        (G, A) bool (default all), goal_alive (G, M) bool (default all).

        Returns (new state, w (G, A, A + M)). Jitted; pass JAX arrays in a hot loop
        (shapes are checked by the trace, not per call).
        """
        g, a = state.prev_present.shape
        m = state.goal_pos.shape[1]
        if tuple(np.shape(agent_pos)) != (g, a, 2):
            raise LfgError("agent_pos", f"expected shape {(g, a, 2)}, got {np.shape(agent_pos)}")
        pres = jnp.ones((g, a), bool) if agent_present is None else jnp.asarray(agent_present, bool)
        alive = jnp.ones((g, m), bool) if goal_alive is None else jnp.asarray(goal_alive, bool)
        return streaming.step(self.params, state, jnp.asarray(agent_pos, jnp.float32), pres, alive)


def _arrays_to_dataset(agent_pos, goal_pos, agent_present, goal_alive, length) -> Dataset:
    if agent_pos is None or goal_pos is None:
        raise LfgError("data", "pass a Dataset or at least agent_pos and goal_pos")
    pos = np.asarray(agent_pos, np.float32)
    gp = np.asarray(goal_pos, np.float32)
    if pos.ndim != 4 or pos.shape[-1] != 2:
        raise LfgError("agent_pos", f"expected shape (G, T, A, 2), got {pos.shape}")
    g, t, a, _ = pos.shape
    if gp.ndim != 3 or gp.shape[0] != g or gp.shape[-1] != 2:
        raise LfgError("goal_pos", f"expected shape ({g}, M, 2), got {gp.shape}")
    m = gp.shape[1]
    pres = np.ones((g, t, a), bool) if agent_present is None else np.asarray(agent_present, bool)
    alive = np.ones((g, t, m), bool) if goal_alive is None else np.asarray(goal_alive, bool)
    ln = np.full(g, t, np.int32) if length is None else np.asarray(length, np.int32)
    return Dataset(
        agent_pos=pos,
        agent_present=pres,
        goal_pos=gp,
        goal_alive=alive,
        leader=np.full((g, t, a), UNKNOWN_LEADER, np.int16),
        action=np.full((g, t, a), -1, np.int8),
        length=ln,
        game_id=np.arange(g, dtype=np.int64),
        is_robot=np.zeros(a, bool),
    )
