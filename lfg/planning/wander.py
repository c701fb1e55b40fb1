"""`wander`: a robot that walks to random waypoints (ours), a baseline that moves but knows
nothing.

Every `every` steps it draws a new waypoint uniformly over the canvas (from its own `seed`,
not the game's key, so two wanderers with different seeds differ on the same games) and
heads there at full speed. It is the moving counterpart of `stay` and `random` (which
hardly leaves its start), and the influence ceiling (`lfg.experiments.ceiling`) plays many
of them to see how much robot movement alone can change a game.
"""

from __future__ import annotations

from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError, check_int
from lfg.game.config import GameConfig
from lfg.game.params import settings_pytree
from lfg.game.state import GameState
from lfg.planning.motion import move_toward, robot_pos
from lfg.planning.task import TaskSpec


class WaypointMemory(eqx.Module):
    """aim: (2, *B) the current waypoint."""

    aim: jax.Array


@settings_pytree(params=("seed", "every"))
@dataclass(frozen=True)
class WanderRobot:
    """Heads for a random waypoint, a new one every `every` steps.

    Attributes:
        seed: the waypoints' seed (the same seed draws the same waypoints in every game of
            a batch position).
        every: steps between waypoints.

    Both are parameters (`lfg.game.params`): traced, wanderers of any seed and period
    share one compiled program (the influence ceiling plays hundreds of them).
    """

    seed: int = 0
    every: int = 40

    def __post_init__(self) -> None:
        object.__setattr__(self, "every", check_int(self.every, "every"))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise LfgError("seed", f"must be an integer, got {self.seed!r}")

    def _waypoints(self, step: jax.Array, shape: tuple[int, ...], canvas: float) -> jax.Array:
        # Traced, the seed is a float32 holding an integer (exact below 2**24).
        seed = jnp.asarray(self.seed).astype(jnp.uint32)
        key = jax.random.fold_in(jax.random.key(seed), step)
        return jax.random.uniform(key, (2, *shape)) * canvas

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> WaypointMemory:
        return WaypointMemory(self._waypoints(jnp.int32(0), state.t.shape, config.canvas))

    def act(self, key, rstate: WaypointMemory, state: GameState, config: GameConfig):
        # Running games step in lock-step (a finished one is frozen and ignores its action),
        # so one draw keyed by the batch's step serves every game.
        every = jnp.asarray(self.every).astype(state.t.dtype)
        fresh = self._waypoints(state.t.max() // every, state.t.shape, config.canvas)
        due = (state.t % every == 0) & (state.t > 0)
        aim = jnp.where(due, fresh, rstate.aim)
        return move_toward(robot_pos(state, config), aim, config.robot_speed), WaypointMemory(aim)
