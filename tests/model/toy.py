"""Tiny synthetic assigned-leader games for the model tests (no simulator needed)."""

from __future__ import annotations

import numpy as np

from lfg.data.dataset import Dataset


def toy_dataset(
    n_games: int = 8,
    n_agents: int = 2,
    n_goals: int = 2,
    n_steps: int = 60,
    seed: int = 0,
    noise: float = 0.2,
    speed: float = 4.0,
) -> Dataset:
    """Agents step toward their fixed leader along the axis of larger displacement.

    Leaders: agent 0 follows a goal; agent i > 0 follows a random goal or a lower-index
    agent (acyclic). With probability `noise` a step is random. Game lengths vary.
    """
    rng = np.random.default_rng(seed)
    g, a, m, t = n_games, n_agents, n_goals, n_steps
    goal_pos = rng.uniform(50, 450, (g, m, 2)).astype(np.float32)
    pos = np.zeros((g, t, a, 2), np.float32)
    pos[:, 0] = rng.uniform(50, 450, (g, a, 2))
    leader = np.zeros((g, a), np.int16)
    for gi in range(g):
        for i in range(a):
            choices = [a + k for k in range(m)] + list(range(i))
            leader[gi, i] = rng.choice(choices)
    moves = np.array([[0, 1], [0, -1], [-1, 0], [1, 0], [0, 0]], np.float32)
    for s in range(1, t):
        ents = np.concatenate([pos[:, s - 1], goal_pos], axis=1)
        for i in range(a):
            tgt = ents[np.arange(g), leader[:, i]]
            d = tgt - pos[:, s - 1, i]
            along_x = np.abs(d[:, 0]) >= np.abs(d[:, 1])
            step = np.where(
                along_x[:, None], [[1, 0]] * np.sign(d[:, :1]), [[0, 1]] * np.sign(d[:, 1:])
            )
            rand = moves[rng.integers(0, 5, g)]
            step = np.where(rng.uniform(size=(g, 1)) < noise, rand, step)
            pos[:, s, i] = pos[:, s - 1, i] + speed * step
    length = rng.integers(t // 2, t + 1, g).astype(np.int32)
    valid = np.arange(t)[None] < length[:, None]
    last = pos[np.arange(g), length - 1]
    pos = np.where(valid[:, :, None, None], pos, last[:, None])
    return Dataset(
        agent_pos=pos,
        agent_present=np.ones((g, t, a), bool),
        goal_pos=goal_pos,
        goal_alive=np.ones((g, t, m), bool),
        leader=np.repeat(leader[:, None], t, axis=1),
        action=np.full((g, t, a), -1, np.int8),
        length=length,
        game_id=np.arange(g, dtype=np.int64),
        is_robot=np.zeros(a, bool),
        meta={"source": "toy"},
    )
