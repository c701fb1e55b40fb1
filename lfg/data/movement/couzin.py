"""Couzin, Krause, Franks & Levin 2005: a moving group led by a few informed individuals.

Couzin, I. D., Krause, J., Franks, N. R. & Levin, S. A. (2005). Effective leadership and
decision-making in animal groups on the move. Nature 433, 513-516.

Each agent avoids neighbours inside its repulsion radius (priority), otherwise aligns with
neighbours in its orientation zone and moves toward those in its attraction zone (the zones
of Couzin et al. 2002). Informed agents also pull toward a preferred direction g with weight
omega. Ground truth: information flows along who-perceives-whom from the informed agents
(initiators, labelled with their own index); an uninformed agent's leader is the perceived
neighbour fewest hops from an informed one (ties: the nearest), or -1 with no path.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from lfg.data.dataset import Dataset
from lfg.data.movement.base import (
    IntRange,
    Uniform,
    check_ranges,
    check_slots,
    game_keys,
    tracks_to_dataset,
)
from lfg.errors import LfgError

__all__ = ["CouzinModel", "StepParams", "leaders", "perceive", "step"]


class StepParams(NamedTuple):
    """One game's update settings (scalars; body lengths, radians, per step)."""

    alpha: jax.Array | float
    orientation_width: jax.Array | float
    attraction_width: jax.Array | float
    speed: jax.Array | float
    turn_rate: jax.Array | float
    blind_angle: jax.Array | float
    omega: jax.Array | float


class _Game(NamedTuple):
    """Everything drawn for one game (scalars; batched (G,) in `simulate`)."""

    p: StepParams
    n_present: jax.Array
    n_informed: jax.Array
    informed_fraction: jax.Array
    stride: jax.Array
    noise: jax.Array
    n_factions: jax.Array
    faction_angle: jax.Array
    direction: jax.Array
    switch_step: jax.Array
    switch_angle: jax.Array


def _unit(v: jax.Array, fallback: jax.Array) -> jax.Array:
    """(..., 2) `v` normalised, or `fallback` where `v` is (nearly) zero."""
    n = jnp.linalg.norm(v, axis=-1, keepdims=True)
    ok = n > 1e-9
    return jnp.where(ok, v / jnp.where(ok, n, 1.0), fallback)


def perceive(
    pos: jax.Array, heading: jax.Array, present: jax.Array, p: StepParams
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Who perceives whom: (A, A) bool `sees[i, j]` (i perceives j), (A, A) distances and
    (A, A, 2) unit vectors from i to j. pos, heading: (A, 2); present: (A,) bool."""
    r = pos[None, :, :] - pos[:, None, :]
    dist = jnp.linalg.norm(r, axis=-1)
    unit = r / jnp.where(dist > 0, dist, 1.0)[..., None]
    reach = p.alpha + p.orientation_width + p.attraction_width
    # Behind i within the blind angle (total width, centred on -heading): not perceived.
    ahead = jnp.einsum("ik,ijk->ij", heading, unit) >= -jnp.cos(p.blind_angle / 2)
    a = pos.shape[0]
    sees = present[:, None] & present[None, :] & ~jnp.eye(a, dtype=bool) & (dist < reach) & ahead
    return sees, dist, unit


def step(
    pos: jax.Array,
    heading: jax.Array,
    present: jax.Array,
    informed: jax.Array,
    pref: jax.Array,
    noise: jax.Array,
    p: StepParams,
) -> tuple[jax.Array, jax.Array]:
    """One update of every agent: new (A, 2) positions and unit headings.

    pos, heading, pref (preferred unit directions): (A, 2); present, informed: (A,) bool;
    noise: (A,) angle (rad) added to each desired direction. Absent agents stay put.
    """
    sees, dist, unit = perceive(pos, heading, present, p)
    zor = sees & (dist < p.alpha)
    zoo = sees & (dist >= p.alpha) & (dist < p.alpha + p.orientation_width)
    zoa = sees & ~zor & ~zoo
    d_r = -jnp.einsum("ij,ijk->ik", zor.astype(pos.dtype), unit)
    d_o = jnp.einsum("ij,jk->ik", zoo.astype(pos.dtype), heading)
    d_a = jnp.einsum("ij,ijk->ik", zoa.astype(pos.dtype), unit)
    has_r, has_o, has_a = zor.any(1)[:, None], zoo.any(1)[:, None], zoa.any(1)[:, None]
    both = 0.5 * (_unit(d_o, heading) + _unit(d_a, heading))
    social = jnp.where(has_o & has_a, both, jnp.where(has_o, d_o, jnp.where(has_a, d_a, heading)))
    d = _unit(jnp.where(has_r, d_r, social), heading)
    d = jnp.where(informed[:, None], _unit(d + p.omega * pref, d), d)
    # Noise perturbs the desired direction; the turn toward it is capped at turn_rate.
    phi = jnp.arctan2(heading[:, 1], heading[:, 0])
    psi = jnp.arctan2(d[:, 1], d[:, 0]) + noise
    turn = jnp.clip(jnp.mod(psi - phi + jnp.pi, 2 * jnp.pi) - jnp.pi, -p.turn_rate, p.turn_rate)
    new_head = jnp.stack([jnp.cos(phi + turn), jnp.sin(phi + turn)], -1)
    new_head = jnp.where(present[:, None], new_head, heading)
    new_pos = jnp.where(present[:, None], pos + p.speed * new_head, pos)
    return new_pos, new_head


def leaders(sees: jax.Array, dist: jax.Array, informed: jax.Array) -> jax.Array:
    """(A,) int32 leader labels from the (A, A) perception graph (`sees[i, j]`: j -> i).

    Informed agents: own index. Others: the perceived neighbour one hop closer (BFS along
    the graph) to the informed set, nearest first; -1 without a path.
    """
    a = sees.shape[0]
    far = jnp.int32(a + 1)
    hop0 = jnp.where(informed, 0, far).astype(jnp.int32)

    def relax(c: tuple[jax.Array, jax.Array]) -> tuple[jax.Array, jax.Array]:
        hop, _ = c
        via = jnp.min(jnp.where(sees, hop[None, :] + 1, far), axis=1)
        new = jnp.minimum(hop, via)
        return new, jnp.any(new != hop)

    hop, _ = jax.lax.while_loop(lambda c: c[1], relax, (hop0, jnp.bool_(True)))
    closer = sees & (hop[None, :] == hop[:, None] - 1)
    best = jnp.argmin(jnp.where(closer, dist, jnp.inf), axis=1).astype(jnp.int32)
    lab = jnp.where(hop < far, best, -1)
    return jnp.where(informed, jnp.arange(a, dtype=jnp.int32), lab)


def _one_game(game: _Game, key: jax.Array, a: int, s: int) -> tuple[jax.Array, jax.Array]:
    """(S, A, 2) positions and (S, A) leaders of one game, every step."""
    k_pos, k_rad, k_head, k_spread, k_rank, k_noise = jax.random.split(key, 6)
    slot = jnp.arange(a)
    present = slot < game.n_present
    # Informed agents are random present slots, so a slot's index says nothing of its role.
    rank = jnp.argsort(jnp.argsort(jax.random.uniform(k_rank, (a,)) + ~present))
    informed = rank < game.n_informed
    second = (game.n_factions == 2) & (rank >= (game.n_informed + 1) // 2)
    half = jnp.where(game.n_factions == 2, game.faction_angle / 2, 0.0)
    p = game.p
    radius = 0.5 * (p.alpha + p.orientation_width + p.attraction_width)
    rho = radius * jnp.sqrt(jax.random.uniform(k_rad, (a,)))
    ang = jax.random.uniform(k_pos, (a,), maxval=2 * jnp.pi)
    pos0 = jnp.stack([rho * jnp.cos(ang), rho * jnp.sin(ang)], -1)
    h = jax.random.uniform(k_head, (), maxval=2 * jnp.pi) + 0.3 * jax.random.normal(k_spread, (a,))
    head0 = jnp.stack([jnp.cos(h), jnp.sin(h)], -1)

    def body(c: tuple[jax.Array, jax.Array], x: tuple[jax.Array, jax.Array]):
        (pos, head), (t, eps) = c, x
        switch = jnp.where(t >= game.switch_step, game.switch_angle, 0.0)
        g = jnp.where(second, game.direction - half, game.direction + half + switch)
        pref = jnp.stack([jnp.cos(g), jnp.sin(g)], -1)
        sees, dist, _ = perceive(pos, head, present, p)
        lab = jnp.where(present, leaders(sees, dist, informed & present), -1)
        return step(pos, head, present, informed, pref, game.noise * eps, p), (pos, lab)

    eps = jax.random.normal(k_noise, (s, a))
    _, (pos, lab) = jax.lax.scan(body, (pos0, head0), (jnp.arange(s), eps))
    return pos, lab


@functools.partial(jax.jit, static_argnames=("a", "s"))
def _games(games: _Game, keys: jax.Array, a: int, s: int) -> tuple[jax.Array, jax.Array]:
    """(G, S, A, 2) positions and (G, S, A) leaders of all games (one key per game)."""
    return jax.vmap(_one_game, in_axes=(0, 0, None, None))(games, keys, a, s)


_PI = math.pi


@dataclass(frozen=True)
class CouzinModel:
    """Couzin et al. 2005 informed-leadership model; each range is drawn once per game.

    n_agents: slots per game; n_steps: simulated steps (1 step = 1 time unit).
    present: agents in a game, the rest absent all game (default: a third of the slots
        to all of them, 10-30 for 30 slots: small groups, as the paper's smallest; larger
        ones need fewer informed).
    record_every: steps between recorded frames (1-3: the sampling rate varies).
    alpha: repulsion radius, body lengths (0.8-1.2: the paper's alpha = 1).
    orientation_width, attraction_width: widths of the zones beyond alpha, body lengths
        (1-5, 3-10: perception reaches 5-16 body lengths, a few times alpha as in the paper,
        and covers the initial disc, so the group starts and stays cohesive).
    speed: s, body lengths per step (0.2-0.5: below alpha, so no one jumps a repulsion zone).
    turn_rate: theta, the largest turn, rad per step (0.15-0.5: a U-turn takes 6-20 steps).
    noise: sigma, sd of the angular noise, rad per step (0-0.1: small next to theta).
    blind_angle: total width of the unseen sector behind an agent, rad (0-pi/2).
    informed_fraction: p, share of present agents that are informed, at least one when p > 0
        (0.05-0.3: the paper's range where a few informed steer the group accurately).
    omega: weight of the preferred direction g (0.2-0.8: informed lead yet stay in the group;
        the paper's groups fragment more often as omega grows).
    n_factions: informed subgroups with different preferred directions (1-2).
    faction_angle: angle between the two factions' directions, rad (0-pi: in the paper, a
        group averages small differences and follows one faction, or splits, at large ones).
    switch_at: fraction of the game after which faction 0 turns its preference by
        switch_angle (0.4-1.6; >= 1: never, about half the games).
    switch_angle: that turn, rad (-pi/2 to pi/2: the group must re-orient to follow).
    """

    name: ClassVar[str] = "couzin"
    n_agents: int = 30
    n_steps: int = 400
    present: IntRange | None = None
    record_every: IntRange = IntRange(1, 3)
    alpha: Uniform = Uniform(0.8, 1.2)
    orientation_width: Uniform = Uniform(1.0, 5.0)
    attraction_width: Uniform = Uniform(3.0, 10.0)
    speed: Uniform = Uniform(0.2, 0.5)
    turn_rate: Uniform = Uniform(0.15, 0.5)
    noise: Uniform = Uniform(0.0, 0.1)
    blind_angle: Uniform = Uniform(0.0, _PI / 2)
    informed_fraction: Uniform = Uniform(0.05, 0.3)
    omega: Uniform = Uniform(0.2, 0.8)
    n_factions: IntRange = IntRange(1, 2)
    faction_angle: Uniform = Uniform(0.0, _PI)
    switch_at: Uniform = Uniform(0.4, 1.6)
    switch_angle: Uniform = Uniform(-_PI / 2, _PI / 2)

    def __post_init__(self) -> None:
        check_slots(self, min_steps=1)
        for f in fields(self):
            kind = type(f.default)
            if kind in (Uniform, IntRange) and not isinstance(getattr(self, f.name), kind):
                raise LfgError(f.name, f"must be a {kind.__name__}(low, high)")
        check_ranges(
            self,
            {
                "present": (1, self.n_agents),
                "record_every": (1, self.n_steps),
                "alpha": (0.01, 100.0),
                "orientation_width": (0.0, 100.0),
                "attraction_width": (0.0, 100.0),
                "speed": (0.0, 100.0),
                "turn_rate": (0.0, _PI),
                "noise": (0.0, _PI),
                "blind_angle": (0.0, _PI),
                "informed_fraction": (0.0, 1.0),
                "omega": (0.0, 100.0),
                "n_factions": (1, 2),
                "faction_angle": (0.0, _PI),
                "switch_at": (0.0, None),
                "switch_angle": (-_PI, _PI),
            },
        )

    def _draw(self, key: jax.Array) -> _Game:
        k = jax.random.split(key, 16)
        p = StepParams(
            *(
                getattr(self, f).sample(k[i])
                for i, f in enumerate(StepParams._fields)  # alpha ... omega
            )
        )
        n_present = self.present.sample(k[7])
        frac = self.informed_fraction.sample(k[8])
        n_inf = jnp.where(frac > 0, jnp.maximum(1, jnp.round(frac * n_present)), 0)
        switch = self.switch_at.sample(k[9])
        return _Game(
            p=p,
            n_present=n_present,
            n_informed=jnp.minimum(n_inf, n_present).astype(jnp.int32),
            informed_fraction=frac,
            stride=self.record_every.sample(k[10]),
            noise=self.noise.sample(k[11]),
            n_factions=self.n_factions.sample(k[12]),
            faction_angle=self.faction_angle.sample(k[13]),
            direction=jax.random.uniform(k[14], (), maxval=2 * jnp.pi),
            switch_step=jnp.floor(jnp.minimum(switch, 2.0) * self.n_steps).astype(jnp.int32),
            switch_angle=self.switch_angle.sample(k[15]),
        )

    def simulate(self, key: jax.Array, n_games: int) -> Dataset:
        """`n_games` games of (n_steps, n_agents); game g depends only on (key, g)."""
        keys = game_keys(key, n_games)
        games = jax.vmap(lambda k: self._draw(jax.random.fold_in(k, 0)))(keys)
        sim_keys = jax.vmap(lambda k: jax.random.fold_in(k, 1))(keys)
        pos, lab = _games(games, sim_keys, self.n_agents, self.n_steps)
        present = (
            np.arange(self.n_agents)[None, None, :] < np.asarray(games.n_present)[:, None, None]
        )
        present = np.broadcast_to(present, lab.shape)
        return tracks_to_dataset(
            pos,
            present,
            lab,
            np.asarray(games.stride),
            model=self.name,
            settings=self,
            seed_key=key,
            units="body lengths",
            game_params=_game_params(games),
        )


def _game_params(games: _Game) -> list[dict[str, Any]]:
    """One JSON-able dict per game of its drawn values."""
    flat = {**games.p._asdict(), **{k: v for k, v in games._asdict().items() if k != "p"}}
    cols = {k: np.asarray(v) for k, v in flat.items()}
    return [{k: v[g].item() for k, v in cols.items()} for g in range(len(cols["stride"]))]
