"""A social-force crowd of walking groups, each led by its front walker.

Helbing & Molnár 1995 (Phys. Rev. E 51, 4282): every pedestrian i relaxes to a desired
velocity, (v_des_i - v_i) / tau, and is pushed from every other pedestrian j by
A exp((2r - d_ij) / B) n_ji, weighted by w = lam + (1 - lam)(1 + cos phi_ij) / 2 (lam < 1:
people react less to those behind them). Moussaïd, Perozo, Garnier, Helbing & Theraulaz
2010 (PLoS ONE 5, e10047) add forces within a walking group: attraction beta_att towards
the group's centre of mass once it is farther than (N - 1) / 2 m, repulsion beta_rep between
members closer than `group_spacing`, and gaze: -beta_gaze alpha_i v_i, alpha_i the head
turn (beyond a 90 degree half field of view) that keeps the centre of mass in sight.

Here each group has a front walker who knows the group's destination (on another edge of a
square scene) and heads for it at its desired speed. Each other member heads for its place
behind the front walker (rows of two, `follow_distance` back per row, `side_offset` to the
side), aiming one second ahead of that place at the front walker's velocity, so it walks at
the front walker's speed plus what it needs to catch up. Speeds are capped at 1.3 x desired.
Groups enter at staggered times from the edges and leave together when their front walker
reaches the destination. Groups do not split or merge.

Ground truth: a member's label is its group's front walker; front walkers and singletons
are initiators (own index); absent agents -1.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import ClassVar, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from lfg.data.dataset import Dataset
from lfg.data.movement.base import (
    IntRange,
    RangeArrays,
    Uniform,
    check_ranges,
    check_slots,
    draw_int,
    draw_uniform,
    game_keys,
    range_arrays,
    record_every_step,
    tracks_to_dataset,
)
from lfg.errors import LfgError

__all__ = ["SocialForceModel"]

_MAX_SPEED_FACTOR = 1.3  # Helbing & Molnár: v_max = 1.3 v0
_LOOK_AHEAD = 1.0  # s: a follower aims where its place will be this much later
_ARRIVE = 0.5  # m from the destination: the group leaves the scene
_FIELD_OF_VIEW = np.pi / 2  # half-angle of the vision field (Moussaïd et al. 2010)
_EPS = 1e-6
# Per-game scalar settings, drawn once per game from the Uniform fields of the same name.
_SCALARS = [
    "speed_spread",
    "tau",
    "strength",
    "range_b",
    "radius",
    "anisotropy",
    "group_attraction",
    "group_repulsion",
    "group_spacing",
    "gaze",
    "noise",
    "follow_distance",
    "side_offset",
    "scene_size",
]


class _Game(NamedTuple):
    """One game's drawn values (A slots); per-agent arrays are (A,), scalars ()."""

    exists: jax.Array  # (A,) bool, slot < present count
    leader: jax.Array  # (A,) int32, the group's front walker (own index for it)
    group: jax.Array  # (A,) int32
    back: jax.Array  # (A,) m behind the front walker
    side: jax.Array  # (A,) m to its left (negative: right)
    enter: jax.Array  # (A,) int32, step the group enters
    start: jax.Array  # (A, 2) m, entry position
    dest: jax.Array  # (A, 2) m, the group's destination
    v0: jax.Array  # (A,) m/s desired speed
    vmax: jax.Array  # (A,) m/s speed cap
    s: dict[str, jax.Array]  # the per-game scalars of `_SCALARS`, and "speed"


@dataclass(frozen=True)
class SocialForceModel:
    """Social-force walking groups following their front walkers in a square scene.

    Attributes (ranges drawn once per game; per-group values once per group):
        n_agents: slots per game. n_steps: simulated steps. dt: s a step (<= 0.25 for a
            stable explicit step at these force stiffnesses).
        present: pedestrians in a game (a sparse to busy 20 m square; default a third of
            the slots to all of them, 8-24 for 24 slots).
        record_every: steps between recorded frames (1-4 at 0.1 s: 0.1-0.4 s; ETH/UCY: 0.4).
        group_size: members per group, 1 (singleton) to 4 (Moussaïd et al. observed groups
            of 2-4 as most groups); the last group of a game may be cut short.
        speed: m/s, the game's mean desired speed (free walking is ~1.0-1.5 m/s).
        speed_spread: m/s, s.d. of each person's desired speed around it.
        tau: s, relaxation time (Helbing & Molnár and Moussaïd et al. use 0.5 s).
        strength: m/s^2, A, repulsion at body contact (~ the relaxation acceleration).
        range_b: m, B, decay length of the repulsion (felt over 1-2 m).
        radius: m, body radius (shoulder half-width 0.2-0.3 m).
        anisotropy: lam, weight of those right behind (0: ignored, 1: isotropic).
        group_attraction: m/s^2, beta_att (Moussaïd et al.: 3).
        group_repulsion: m/s^2, beta_rep (Moussaïd et al.: 1).
        group_spacing: m, members closer than this push apart (under arm's length; below
            the places' spacing, so a group in formation does not push its front walker on).
        gaze: 1/s, beta_gaze; below Moussaïd's 4, since a front walker, ahead by design,
            turns its head 60-90 degrees and would nearly stop; with it groups walk 10-30 %
            slower than singletons (as observed), without it faster (pushed from behind).
        noise: m/s^2, s.d. of a random force a step (fluctuations in walking).
        follow_distance: m, a follower's place behind the front walker, per row.
        side_offset: m, its place to the side (members abreast ~0.6-1.0 m apart).
        scene_size: m, side of the square.
        enter_time: s, each group's entry time (staggered arrivals).
    """

    name: ClassVar[str] = "social_force"
    n_agents: int = 24
    n_steps: int = 300
    dt: float = 0.1
    present: IntRange | None = None
    record_every: IntRange = IntRange(1, 4)
    group_size: IntRange = IntRange(1, 4)
    speed: Uniform = Uniform(1.1, 1.4)
    speed_spread: Uniform = Uniform(0.0, 0.15)
    tau: Uniform = Uniform(0.4, 0.6)
    strength: Uniform = Uniform(1.5, 3.0)
    range_b: Uniform = Uniform(0.3, 0.6)
    radius: Uniform = Uniform(0.2, 0.3)
    anisotropy: Uniform = Uniform(0.1, 0.5)
    group_attraction: Uniform = Uniform(1.0, 3.0)
    group_repulsion: Uniform = Uniform(0.5, 1.5)
    group_spacing: Uniform = Uniform(0.5, 0.7)
    gaze: Uniform = Uniform(0.2, 0.8)
    noise: Uniform = Uniform(0.0, 0.3)
    follow_distance: Uniform = Uniform(0.5, 0.9)
    side_offset: Uniform = Uniform(0.3, 0.45)
    scene_size: Uniform = Uniform(16.0, 24.0)
    enter_time: Uniform = Uniform(0.0, 10.0)

    def __post_init__(self) -> None:
        check_slots(self, min_steps=2)
        if not (isinstance(self.dt, int | float) and 0.0 < self.dt <= 0.25):
            raise LfgError("dt", f"must be a number of seconds in (0, 0.25], got {self.dt!r}")
        check_ranges(
            self,
            {
                "present": (1, self.n_agents),
                "record_every": (1, self.n_steps),
                "group_size": (1, self.n_agents),
                "speed": (0.1, 3.0),
                "speed_spread": (0.0, 0.5),
                "tau": (0.05, 5.0),
                "strength": (0.0, 20.0),
                "range_b": (0.01, 5.0),
                "radius": (0.05, 0.5),
                "anisotropy": (0.0, 1.0),
                "group_attraction": (0.0, 20.0),
                "group_repulsion": (0.0, 20.0),
                "group_spacing": (0.0, 5.0),
                "gaze": (0.0, 10.0),
                "noise": (0.0, 5.0),
                "follow_distance": (0.0, 5.0),
                "side_offset": (0.0, 5.0),
                "scene_size": (2.0, 1000.0),
                "enter_time": (0.0, None),
            },
        )

    def simulate(self, key: jax.Array, n_games: int) -> Dataset:
        """`n_games` games; game g depends only on (key, g)."""
        keys = game_keys(key, n_games)
        out = _simulate_jit(range_arrays(self), keys, self.dt, self.n_agents, self.n_steps)
        game, pos, present = jax.tree.map(np.asarray, out)
        stride, _ = record_every_step(keys, self.record_every, self.n_steps)
        leader = np.where(present, game.leader[:, None, :], -1)
        return tracks_to_dataset(
            pos,
            present,
            leader,
            stride,
            model=self.name,
            settings=self,
            seed_key=key,
            units="metres",
            game_params=[_params_of(game, g, int(stride[g])) for g in range(n_games)],
        )


def _params_of(game: _Game, g: int, stride: int) -> dict:
    """Game g's drawn values as JSON-able Python values."""
    ex = game.exists[g]
    fronts = np.flatnonzero(ex & (game.leader[g] == np.arange(ex.size)))
    return {
        "present": int(ex.sum()),
        "stride": stride,
        **{k: round(float(v[g]), 6) for k, v in game.s.items()},
        "front_walkers": fronts.tolist(),
        "group_sizes": [int((ex & (game.leader[g] == f)).sum()) for f in fronts],
        "enter_step": game.enter[g][fronts].tolist(),
        "destination": game.dest[g][fronts].astype(float).round(3).tolist(),
        "desired_speed": game.v0[g][ex].astype(float).round(4).tolist(),
    }


def _edge_point(edge: jax.Array, u: jax.Array, size: jax.Array) -> jax.Array:
    """(..., 2) the point at distance u along edge 0-3 (bottom, right, top, left) of the
    square [0, size]^2, going counter-clockwise."""
    corner = jnp.asarray([[0, 0], [1, 0], [1, 1], [0, 1]], jnp.float32)[edge] * size
    along = jnp.asarray([[1, 0], [0, 1], [-1, 0], [0, -1]], jnp.float32)[edge]
    return corner + u[..., None] * along


def _unit(v: jax.Array) -> jax.Array:
    """(..., 2) v / |v|; 0 for v = 0."""
    return v / jnp.maximum(jnp.linalg.norm(v, axis=-1, keepdims=True), _EPS)


def _draw(r: RangeArrays, key: jax.Array, a: int, dt: jax.Array) -> _Game:
    """One game's values from the ranges (traced, so new ranges do not recompile)."""
    k = dict(
        zip(
            _SCALARS + ["speed", "n", "sizes", "edges", "u", "v0", "t"],
            jax.random.split(key, len(_SCALARS) + 7),
            strict=True,
        )
    )
    s = {name: draw_uniform(r[name], k[name]) for name in _SCALARS + ["speed"]}
    n = draw_int(r["present"], k["n"])
    sizes = draw_int(r["group_size"], k["sizes"], (a,))
    ends = jnp.cumsum(sizes)
    i = jnp.arange(a)
    group = jnp.searchsorted(ends, i, side="right").astype(jnp.int32)
    leader = (ends[group] - sizes[group]).astype(jnp.int32)
    rank = i - leader
    # Per group (indexed by group id): entry edge, destination on another edge, timing.
    entry = jax.random.randint(k["edges"], (a,), 0, 4)
    exit_ = (entry + jax.random.randint(jax.random.fold_in(k["edges"], 1), (a,), 1, 4)) % 4
    size = s["scene_size"]
    u = jax.random.uniform(k["u"], (2, a), minval=0.15, maxval=0.85) * size
    start0 = _edge_point(entry, u[0], size)[group]
    dest = _edge_point(exit_, u[1], size)[group]
    h = _unit(dest - start0)
    row = (rank + 1) // 2
    back = row * s["follow_distance"]
    side = jnp.where(rank % 2 == 1, 1.0, -1.0) * s["side_offset"] * (rank > 0)
    start = start0 - back[:, None] * h + side[:, None] * jnp.stack([-h[:, 1], h[:, 0]], -1)
    enter = jnp.round(draw_uniform(r["enter_time"], k["t"], (a,)) / dt).astype(jnp.int32)[group]
    v0 = jnp.maximum(s["speed"] + s["speed_spread"] * jax.random.normal(k["v0"], (a,)), 0.3)
    # A follower may always walk as fast as its front walker can, so it can keep up.
    vmax = _MAX_SPEED_FACTOR * jnp.maximum(v0, v0[leader])
    return _Game(i < n, leader, group, back, side, enter, start, dest, v0, vmax, s)


def _accel(g: _Game, pos: jax.Array, vel: jax.Array, present: jax.Array) -> jax.Array:
    """(A, 2) m/s^2 social-force acceleration of everyone (absent slots exert none).

    pos, vel: (A, 2); present: (A,) bool.
    """
    s = g.s
    a = pos.shape[0]
    front = g.leader == jnp.arange(a)
    # Desired velocity: front walkers head for the destination, members for their place.
    xl, vl = pos[g.leader], vel[g.leader]
    h = _unit(g.dest - xl)
    place = xl - g.back[:, None] * h + g.side[:, None] * jnp.stack([-h[:, 1], h[:, 0]], -1)
    aim = place + _LOOK_AHEAD * vl - pos
    want = jnp.minimum(g.vmax, jnp.linalg.norm(aim, axis=-1) / _LOOK_AHEAD)
    v_des = jnp.where(
        front[:, None], g.v0[:, None] * _unit(g.dest - pos), want[:, None] * _unit(aim)
    )
    f = (v_des - vel) / s["tau"]
    # Pairwise repulsion, anisotropic: phi is the angle between i's heading and j.
    diff = pos[:, None, :] - pos[None, :, :]  # (A, A, 2): x_i - x_j
    dist = jnp.linalg.norm(diff, axis=-1)
    n_ij = diff / jnp.maximum(dist, _EPS)[..., None]
    e = _unit(vel)
    cos_phi = -jnp.einsum("id,ijd->ij", e, n_ij)
    w = s["anisotropy"] + (1 - s["anisotropy"]) * (1 + cos_phi) / 2
    pair = present[:, None] & present[None, :] & ~jnp.eye(a, dtype=bool)
    mag = s["strength"] * jnp.exp((2 * s["radius"] - dist) / s["range_b"]) * w
    f = f + jnp.sum(jnp.where(pair, mag, 0.0)[..., None] * n_ij, axis=1)
    # Group forces (Moussaïd et al. 2010), from the present members' centre of mass.
    mates = (g.group[:, None] == g.group[None, :]) & present[:, None] & present[None, :]
    n_g = mates.sum(1)
    com = (mates[..., None] * pos[None]).sum(1) / jnp.maximum(n_g, 1)[:, None]
    to_com = com - pos
    far = jnp.linalg.norm(to_com, axis=-1) > (n_g - 1) / 2
    attract = jnp.where(far, s["group_attraction"], 0.0)[:, None] * _unit(to_com)
    close = mates & pair & (dist < s["group_spacing"])
    repel = s["group_repulsion"] * jnp.sum(close[..., None] * n_ij, axis=1)
    cos_t = jnp.clip(jnp.sum(e * _unit(to_com), axis=-1), -1.0, 1.0)
    alpha = jnp.maximum(jnp.arccos(cos_t) - _FIELD_OF_VIEW, 0.0)
    gaze = -s["gaze"] * alpha[:, None] * vel
    return f + jnp.where((n_g > 1)[:, None], attract + repel + gaze, 0.0)


def _step(
    g: _Game, pos: jax.Array, vel: jax.Array, present: jax.Array, noise: jax.Array, dt: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """One explicit step (velocity first, then position) of the present agents.

    noise: (A, 2) standard normals. Returns new (A, 2) positions and velocities.
    """
    v = vel + dt * (_accel(g, pos, vel, present) + g.s["noise"] * noise)
    speed = jnp.linalg.norm(v, axis=-1, keepdims=True)
    v = v * jnp.minimum(1.0, g.vmax[:, None] / jnp.maximum(speed, _EPS))
    on = present[:, None]
    return jnp.where(on, pos + dt * v, pos), jnp.where(on, v, vel)


def _run(
    r: RangeArrays, key: jax.Array, dt: jax.Array, a: int, n_steps: int
) -> tuple[_Game, jax.Array, jax.Array]:
    """One game: its values, (S, A, 2) positions and (S, A) presence at every step."""
    k_draw, k_run = jax.random.split(key)
    g = _draw(r, k_draw, a, dt)
    vel0 = g.v0[g.leader][:, None] * _unit(g.dest - g.start)

    def body(carry, xs):
        pos, vel, gone = carry
        t, k = xs
        present = g.exists & (t >= g.enter) & ~gone
        pos, vel = _step(g, pos, vel, present, jax.random.normal(k, (a, 2)), dt)
        arrived = present & (jnp.linalg.norm(g.dest - pos, axis=-1) < _ARRIVE)
        # The whole group leaves with its front walker, so labels never point at an absentee.
        return (pos, vel, gone | arrived[g.leader]), (carry[0], present)

    xs = (jnp.arange(n_steps), jax.random.split(k_run, n_steps))
    _, (pos, present) = jax.lax.scan(body, (g.start, vel0, jnp.zeros(a, bool)), xs)
    return g, pos, present


def _simulate(
    r: RangeArrays, keys: jax.Array, dt: jax.Array, a: int, n_steps: int
) -> tuple[_Game, jax.Array, jax.Array]:
    """G games (keys: (G,)): their values, (G, S, A, 2) positions, (G, S, A) presence."""
    return jax.vmap(partial(_run, dt=dt, a=a, n_steps=n_steps), in_axes=(None, 0))(r, keys)


_simulate_jit = jax.jit(_simulate, static_argnums=(3, 4))
