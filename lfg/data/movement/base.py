"""What every movement model shares: ranges of settings, the interface, and the Dataset.

A *movement model* is a published model of collective motion with a known leader of every
agent at every step (docs/movement-models.md). Each one is a frozen dataclass of settings
(mostly `Uniform` / `IntRange` ranges, sampled once per game) with one method,
`simulate(key, n_games) -> Dataset`. Its games are of one size: `n_agents` slots, of which a
random number are present.

Leader labels follow `Dataset.leader` with one addition for data without goals (M = 0): an
agent labelled with its own index is an *initiator* (it leads itself); -1 stays "unknown".
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar, Protocol, runtime_checkable

import jax
import jax.numpy as jnp
import numpy as np

import lfg
from lfg.data.dataset import UNKNOWN_LEADER, Dataset
from lfg.errors import LfgError, check_int

__all__ = [
    "IntRange",
    "MovementModel",
    "Uniform",
    "RangeArrays",
    "check_ranges",
    "check_slots",
    "default_present",
    "draw_int",
    "draw_uniform",
    "game_keys",
    "range_arrays",
    "record_every_step",
    "tracks_to_dataset",
]


@dataclass(frozen=True)
class Uniform:
    """A real setting drawn uniformly from [low, high] once per game (low == high: fixed)."""

    low: float
    high: float

    def check(self, field: str, minimum: float | None = None, maximum: float | None = None):
        if not (np.isfinite(self.low) and np.isfinite(self.high)) or self.low > self.high:
            raise LfgError(field, f"need finite low <= high, got [{self.low}, {self.high}]")
        if minimum is not None and self.low < minimum:
            raise LfgError(field, f"must be >= {minimum}, got low {self.low}")
        if maximum is not None and self.high > maximum:
            raise LfgError(field, f"must be <= {maximum}, got high {self.high}")

    def sample(self, key: jax.Array, shape: tuple[int, ...] = ()) -> jax.Array:
        """(*shape) float32 draws."""
        return jax.random.uniform(key, shape, jnp.float32, self.low, self.high)


@dataclass(frozen=True)
class IntRange:
    """An integer setting drawn uniformly from {low, ..., high} once per game."""

    low: int
    high: int

    def check(self, field: str, minimum: int = 0, maximum: int | None = None) -> None:
        check_int(self.low, f"{field}.low", minimum)
        check_int(self.high, f"{field}.high", minimum)
        if self.low > self.high:
            raise LfgError(field, f"need low <= high, got [{self.low}, {self.high}]")
        if maximum is not None and self.high > maximum:
            raise LfgError(field, f"must be <= {maximum}, got high {self.high}")

    def sample(self, key: jax.Array, shape: tuple[int, ...] = ()) -> jax.Array:
        """(*shape) int32 draws."""
        return jax.random.randint(key, shape, self.low, self.high + 1, jnp.int32)


def default_present(n_agents: int) -> IntRange:
    """Agents present in a game when a model is not told: a third of the slots (at least
    2, so that there is someone to follow) to all of them."""
    return IntRange(min(n_agents, max(2, n_agents // 3)), n_agents)


def check_slots(settings: Any, min_steps: int) -> None:
    """Check a model's `n_agents` (>= 1) and `n_steps` (>= min_steps), and give it the
    default `present` range when it has none (settings is a frozen dataclass)."""
    check_int(settings.n_agents, "n_agents", 1)
    check_int(settings.n_steps, "n_steps", min_steps)
    if settings.present is None:
        object.__setattr__(settings, "present", default_present(settings.n_agents))


def check_ranges(settings: Any, bounds: dict[str, tuple[float | None, float | None]]) -> None:
    """Check every `Uniform` / `IntRange` field of `settings` against `bounds[name]`
    (min, max; a field not in `bounds` is only checked for order)."""
    for f in fields(settings):
        v = getattr(settings, f.name)
        lo, hi = bounds.get(f.name, (None, None))
        if isinstance(v, Uniform):
            v.check(f.name, lo, hi)
        elif isinstance(v, IntRange):
            v.check(f.name, 0 if lo is None else int(lo), None if hi is None else int(hi))


_STRIDE_STREAM = 0x5EED  # fold_in data of the stride draws

# name -> (low, high) of every range field, as arrays: traced, so one compiled program
# serves every value of the settings (only shapes and step counts are static).
RangeArrays = dict[str, tuple[jax.Array, jax.Array]]


def range_arrays(settings: Any) -> RangeArrays:
    """The `Uniform` (float32) and `IntRange` (int32) fields of `settings` as arrays."""
    out: RangeArrays = {}
    for f in fields(settings):
        v = getattr(settings, f.name)
        if isinstance(v, Uniform):
            out[f.name] = (jnp.float32(v.low), jnp.float32(v.high))
        elif isinstance(v, IntRange):
            out[f.name] = (jnp.int32(v.low), jnp.int32(v.high))
    return out


def draw_uniform(r: tuple[jax.Array, jax.Array], key: jax.Array, shape=()) -> jax.Array:
    """(*shape) float32 draws from a traced [low, high]."""
    return jax.random.uniform(key, shape, jnp.float32, r[0], r[1])


def draw_int(r: tuple[jax.Array, jax.Array], key: jax.Array, shape=()) -> jax.Array:
    """(*shape) int32 draws from a traced {low, ..., high}."""
    return jax.random.randint(key, shape, r[0], r[1] + 1, jnp.int32)


@runtime_checkable
class MovementModel(Protocol):
    """A model of collective motion with known leaders (one file per model)."""

    name: ClassVar[str]
    n_agents: int

    def simulate(self, key: jax.Array, n_games: int) -> Dataset:
        """`n_games` games; game g depends only on (key, g)."""
        ...


def game_keys(key: jax.Array, n_games: int) -> jax.Array:
    """(G,) one key per game, `fold_in(key, g)`: game g depends only on (key, g), whatever
    the number of games. Raises `LfgError("n_games")` unless n_games >= 1."""
    n = check_int(n_games, "n_games", 1)
    return jax.vmap(lambda g: jax.random.fold_in(key, g))(jnp.arange(n))


def record_every_step(
    keys: jax.Array, every: IntRange, n_steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """(G,) recording stride of each game (its sampling rate) and (G,) recorded length.

    keys: (G,) the games' own keys; game g's stride depends only on keys[g] (drawn from a
    stream of its own, so the key may seed the game's other draws too).
    """
    lo, hi = jnp.int32(every.low), jnp.int32(every.high)
    k = jax.vmap(lambda key: draw_int((lo, hi), jax.random.fold_in(key, _STRIDE_STREAM)))(keys)
    k = np.asarray(k, np.int64)
    return k, (n_steps - 1) // k + 1


def tracks_to_dataset(
    pos: Any,
    present: Any,
    leader: Any,
    stride: np.ndarray,
    *,
    model: str,
    settings: Any,
    seed_key: jax.Array,
    units: str,
    game_params: list[dict[str, Any]],
) -> Dataset:
    """A goal-less `Dataset` of simulated tracks, each game recorded every `stride[g]` steps.

    Args:
        pos: (G, S, A, 2) simulated positions; present: (G, S, A) bool; leader: (G, S, A)
            int (own index: initiator, -1: unknown), all at every simulated step.
        stride: (G,) int >= 1, steps between records of each game.
        game_params: one dict per game of the settings drawn for it (JSON-able).
    """
    pos = np.asarray(pos, np.float32)
    present = np.asarray(present, bool)
    leader = np.asarray(leader)
    g, s, a = present.shape
    stride = np.asarray(stride, np.int64)
    length = (s - 1) // stride + 1
    t = int(length.max())
    idx = np.minimum(np.arange(t)[None, :] * stride[:, None], s - 1)  # (G, T)
    idx = np.where(
        np.arange(t)[None, :] < length[:, None], idx, (length[:, None] - 1) * stride[:, None]
    )
    take = idx[:, :, None]
    out_pos = np.take_along_axis(pos, take[..., None], axis=1)
    out_present = np.take_along_axis(present, take, axis=1)
    out_leader = np.take_along_axis(leader, take, axis=1)
    out_leader = np.where(out_present, out_leader, UNKNOWN_LEADER).astype(np.int16)
    # An absent agent's position is not data: keep it finite, at its last present place.
    meta = {
        "source": f"movement:{model}",
        "package_version": lfg.__version__,
        "movement_model": model,
        "settings": asdict(settings),  # made JSON by the Parquet writer
        "units": units,
        "key": np.asarray(jax.random.key_data(seed_key)).tolist(),
        "game_params": game_params,
        "initiator_label": "own index (no goals)",
    }
    ds = Dataset(
        agent_pos=out_pos,
        agent_present=out_present,
        goal_pos=np.zeros((g, 0, 2), np.float32),
        goal_alive=np.zeros((g, t, 0), bool),
        leader=out_leader,
        action=np.full((g, t, a), -1, np.int8),
        length=length.astype(np.int32),
        game_id=np.arange(g, dtype=np.int64),
        is_robot=np.zeros(a, bool),
        meta=meta,
    )
    ds.validate()
    return ds
