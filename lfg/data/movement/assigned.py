"""Our game's assigned-leader humans as a movement model (paper Sec. III-A; goals kept)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import jax

from lfg.data.dataset import Dataset
from lfg.data.simulate import simulate_dataset
from lfg.errors import check_int
from lfg.game.config import GameConfig
from lfg.humans.presets import load_humans

__all__ = ["AssignedLeaderGames"]


@dataclass(frozen=True)
class AssignedLeaderGames:
    """The pursuit-evasion game's simulated humans, each following its assigned leader.

    Unlike the other movement models these games have goals: an initiator's label is the
    goal it heads for (column >= `n_agents`), as everywhere in lfg.

    Attributes:
        n_agents: players per game. n_goals: goals per game (>= 1).
        humans: a human-model preset name or FILE.json (`lfg.humans.presets.load_humans`).
        max_steps: the game's time limit.
    """

    name: ClassVar[str] = "assigned"
    n_agents: int = 3
    n_goals: int = 2
    humans: str = "default"
    max_steps: int = 1000

    def __post_init__(self) -> None:
        check_int(self.n_agents, "n_agents", 1)
        check_int(self.n_goals, "n_goals", 1)
        check_int(self.max_steps, "max_steps", 1)

    def simulate(self, key: jax.Array, n_games: int) -> Dataset:
        """`n_games` games of `lfg.data.simulate.simulate_dataset`, seeded from `key`."""
        check_int(n_games, "n_games", 1)
        preset = load_humans(self.humans)
        config = preset.game(
            GameConfig(n_humans=self.n_agents, n_goals=self.n_goals, max_steps=self.max_steps)
        )
        seed = int(jax.random.randint(key, (), 0, 2**31 - 1))
        return simulate_dataset(
            self.n_agents, self.n_goals, n_games, seed, config=config, humans=preset.assigned()
        )
