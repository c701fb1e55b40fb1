"""A PettingZoo `ParallelEnv` of the pursuit-evasion game."""

from __future__ import annotations

from collections import deque
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from lfg.errors import LfgError
from lfg.game.actions import N_ACTIONS
from lfg.game.config import GameConfig
from lfg.game.core import reset
from lfg.game.state import GameState
from lfg.game.team import TeamStep, team_step


@eqx.filter_jit
def _team_step(key, state, hstate, humans, config, people, robot_action) -> TeamStep:
    # The caller's actions play the people (or the robot, beside simulated humans).
    return team_step(
        key, state, hstate, None, humans, None, config, people=people, robot_action=robot_action
    )


class PursuitEvasionEnv(ParallelEnv):
    """Pursuers (humans "human_i", and "robot" if the config has one) chase stationary goals.

    Every agent is controlled by the caller unless `humans` is given, in which case the
    humans are simulated by that `lfg.humans` model and only the robot is exposed.

    Observation of an agent (float32 in [0, 1], divided by the canvas): its own (x, y), then
    every other agent's (x, y) in index order, then each goal's (x, y, alive).
    Reward (shared): the number of goals captured this step. Termination: the game ended by
    capture; truncation: the time limit.
    """

    metadata = {"render_modes": ["rgb_array"], "name": "lfg_pursuit_evasion_v0"}

    def __init__(
        self,
        config: GameConfig | None = None,
        render_mode: str | None = None,
        humans: Any = None,
        trail: int = 60,
    ) -> None:
        self.config = config or GameConfig(n_humans=3, n_goals=2, has_robot=True, capture_count=2)
        if render_mode not in (None, "rgb_array"):
            raise LfgError("render_mode", f"must be None or 'rgb_array', got {render_mode!r}")
        if humans is not None and not self.config.has_robot:
            raise LfgError("humans", "simulated humans leave nobody to control: add a robot")
        self.render_mode = render_mode
        self.humans = humans
        c = self.config
        names = [f"human_{i}" for i in range(c.n_humans)] + (["robot"] if c.has_robot else [])
        self._index = {n: i for i, n in enumerate(names)}
        self.possible_agents = ["robot"] if humans is not None else names
        self.agents: list[str] = []
        dim = 2 * c.n_agents + 3 * c.n_goals
        self._obs_space = spaces.Box(0.0, 1.0, shape=(dim,), dtype=np.float32)
        self._act_space = spaces.Discrete(N_ACTIONS)
        self._trail: deque[np.ndarray] = deque(maxlen=trail)
        self._state: GameState | None = None
        self._hstate = None
        self._key = jax.random.key(0)

    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_space

    def _observe(self) -> dict[str, np.ndarray]:
        s = self._state
        c = self.config
        pos = np.asarray(s.agent_pos) / c.canvas
        goals = np.concatenate(
            [np.asarray(s.goal_pos) / c.canvas, np.asarray(s.goal_alive, np.float32)[:, None]],
            axis=1,
        ).reshape(-1)
        out = {}
        for name in self.agents:
            i = self._index[name]
            order = [i] + [j for j in range(c.n_agents) if j != i]
            out[name] = np.concatenate([pos[order].reshape(-1), goals]).astype(np.float32)
        return out

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is None:
            seed = int(np.random.default_rng().integers(2**31))
        self._key, k_reset, k_h = jax.random.split(jax.random.key(seed), 3)
        self._state = reset(k_reset, self.config)
        if self.humans is not None:
            self._hstate = self.humans.init(k_h, self._state, self.config)
        self.agents = list(self.possible_agents)
        self._trail.clear()
        self._trail.append(np.asarray(self._state.agent_pos))
        return self._observe(), {a: {} for a in self.agents}

    def step(self, actions: dict[str, int]):
        if self._state is None or not self.agents:
            raise LfgError("step", "call reset() first (the episode is over or never began)")
        c = self.config
        acts = np.zeros(c.n_agents, np.int32)
        for name, a in actions.items():
            if name not in self._index or name not in self.agents:
                raise LfgError("actions", f"unknown agent {name!r}; allowed {self.agents}")
            if not 0 <= int(a) < N_ACTIONS:
                raise LfgError("actions", f"action of {name} must be in 0..{N_ACTIONS - 1}")
            acts[self._index[name]] = int(a)
        if self.humans is not None:
            people, robot_action = None, jnp.asarray(acts[c.robot_index])
        else:
            people = jnp.asarray(acts[: c.n_humans])
            robot_action = jnp.asarray(acts[c.robot_index]) if c.has_robot else None
        before = int(np.asarray(self._state.goal_alive).sum())
        ts = _team_step(self._key, self._state, self._hstate, self.humans, c, people, robot_action)
        self._key, self._state, self._hstate = ts.key, ts.state, ts.hstate
        self._trail.append(np.asarray(self._state.agent_pos))
        captured = before - int(np.asarray(self._state.goal_alive).sum())
        done = bool(self._state.done)
        truncated = done and int(self._state.t) >= c.max_steps and captured == 0
        obs = self._observe()
        rewards = {a: float(captured) for a in self.agents}
        terms = {a: done and not truncated for a in self.agents}
        truncs = {a: truncated for a in self.agents}
        infos = {a: {"t": int(self._state.t)} for a in self.agents}
        if done:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def render(self) -> np.ndarray | None:
        if self.render_mode is None or self._state is None:
            return None
        from lfg.render import render_state

        s = self._state
        is_robot = np.zeros(self.config.n_agents, bool)
        if self.config.has_robot:
            is_robot[self.config.robot_index] = True
        return render_state(
            np.asarray(s.agent_pos),
            np.stack(self._trail),
            np.asarray(s.goal_pos),
            np.asarray(s.goal_alive),
            is_robot,
            self.config.canvas,
            500,
        )

    def state(self) -> np.ndarray:
        s = self._state
        return np.concatenate(
            [np.asarray(s.agent_pos).reshape(-1), np.asarray(s.goal_pos).reshape(-1)]
        ).astype(np.float32)

    def close(self) -> None:
        pass
