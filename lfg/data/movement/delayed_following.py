"""Time-delayed following in a changing hierarchy, as measured in pigeon flocks.

Nagy, Ákos, Biro & Vicsek 2010 (Nature 464, "Hierarchical group dynamics in pigeon
flocks") found that each bird turns the way a bird above it in a hierarchy turned tau
seconds earlier. Here every follower i has one leader L(i) of higher rank and steers
towards

    u(m_L(t - tau_i)) + a (p_L(t) - d u(h_L(t)) + o_i d u_perp(h_L(t)) - p_i(t)) / d

(the direction m_L of the leader's move tau_i steps ago, plus a pull towards its place
behind the leader at spacing d and lateral offset o_i), turning at most `max_turn` a step,
with angular noise, and speeding up when it falls behind. Nagy's directional correlation
of a follower's moves with its leader's then peaks at a lag of tau_i steps (tested).
Initiators (rank tops) walk a correlated random walk.

The hierarchy changes: a follower may re-pick its leader among the agents ranked above it
(`switch_rate`), split off as the initiator of a new faction (`split_rate`), and an
initiator may join an agent ranked above it (`merge_rate`). Ranks are fixed per game, so
every leader chain climbs the ranks and ends at an initiator: the labels are acyclic.

Ground truth: a follower's label is L(i), the agent whose delayed heading it copies; an
initiator's label is its own index.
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
    tracks_to_dataset,
)
from lfg.errors import LfgError

__all__ = ["MAX_DELAY", "DelayedFollowingModel"]

# A follower's speed grows with how far it trails its place, by this much per spacing,
# within these factors of its own speed (pigeons catch up; they do not teleport).
_CATCH_UP_GAIN = 0.3
_SPEED_FACTORS = (0.5, 2.0)
# The ring buffer of past headings: the longest delay a follower may have. Fixed, so that
# the delay range is a traced setting like the others (one compile per shape).
MAX_DELAY = 16
# Agents closer than this share of the spacing push apart (bodies do not overlap).
_MIN_GAP_SHARE = 0.4


class _Params(NamedTuple):
    """One game's drawn settings (A agents)."""

    present: jax.Array  # (A,) bool
    priority: jax.Array  # (A,) float32: rank (smaller is higher), inf for absent slots
    speed: jax.Array  # (A,) float32, distance a step
    delay: jax.Array  # (A,) int32, steps
    offset: jax.Array  # (A,) float32, lateral offset behind the leader, in spacings
    spacing: jax.Array  # () float32
    attraction: jax.Array  # ()
    max_turn: jax.Array  # () rad a step
    noise: jax.Array  # () rad a step (followers)
    wander: jax.Array  # () rad a step (initiators)
    switch_rate: jax.Array  # () per follower a step
    split_rate: jax.Array  # ()
    merge_rate: jax.Array  # ()
    factions: jax.Array  # () int32, initiators at the start


class _State(NamedTuple):
    pos: jax.Array  # (A, 2)
    heading: jax.Array  # (A,) rad
    history: jax.Array  # (H, A) headings of the last H steps (ring buffer)
    leader: jax.Array  # (A,) int32, own index for initiators
    t: jax.Array  # () int32


@dataclass(frozen=True)
class DelayedFollowingModel:
    """Pigeon-like flocks: followers copy a higher-ranked leader's heading tau steps late.

    Attributes (ranges are drawn once per game; distances in units of one step at unit
    speed, so `speed` ~ 1):
        n_agents: slots per game. n_steps: simulated steps per game.
        present: agents in a game (default: a third of the slots to all of them).
        record_every: steps between recorded frames (the sampling rate).
        speed: mean distance a step; each agent's own is within `speed_spread` of it.
        delay: each follower's tau in 1..MAX_DELAY (16), in steps: its moves copy its
            leader's of tau steps before (Nagy: up to ~0.4 s, i.e. a few frames at their sampling).
        spacing: preferred distance behind the leader (a few body lengths).
        attraction: weight a of the pull to the place behind the leader.
        max_turn: the most a heading turns in a step (rad).
        noise: followers' angular noise (rad a step). wander: initiators' turning noise.
        factions: initiators at the start (1: one flock; more: it splits), at most the
            agents present.
        switch_rate, split_rate, merge_rate: chance a step that a follower re-picks its
            leader, that it splits off as an initiator, that an initiator joins another.
    """

    name: ClassVar[str] = "delayed_following"
    n_agents: int = 12
    n_steps: int = 400
    present: IntRange | None = None
    record_every: IntRange = IntRange(1, 3)
    speed: Uniform = Uniform(0.7, 1.3)
    speed_spread: Uniform = Uniform(0.0, 0.1)
    delay: IntRange = IntRange(1, 6)
    spacing: Uniform = Uniform(1.5, 4.0)
    attraction: Uniform = Uniform(0.2, 0.8)
    max_turn: Uniform = Uniform(0.2, 0.6)
    noise: Uniform = Uniform(0.01, 0.1)
    wander: Uniform = Uniform(0.05, 0.2)
    factions: IntRange = IntRange(1, 2)
    switch_rate: Uniform = Uniform(0.0, 0.005)
    split_rate: Uniform = Uniform(0.0, 0.002)
    merge_rate: Uniform = Uniform(0.0, 0.004)

    def __post_init__(self) -> None:
        check_slots(self, min_steps=2)
        check_ranges(
            self,
            {
                "present": (1, self.n_agents),
                "record_every": (1, None),
                "speed": (0.0, None),
                "speed_spread": (0.0, 0.9),
                "delay": (1, MAX_DELAY),
                "spacing": (1e-3, None),
                "attraction": (0.0, None),
                "max_turn": (0.0, np.pi),
                "noise": (0.0, None),
                "wander": (0.0, None),
                "factions": (1, None),
                "switch_rate": (0.0, 1.0),
                "split_rate": (0.0, 1.0),
                "merge_rate": (0.0, 1.0),
            },
        )
        if self.speed.low <= 0:
            raise LfgError("speed", f"must be > 0, got low {self.speed.low}")

    def simulate(self, key: jax.Array, n_games: int) -> Dataset:
        """`n_games` flocks; game g depends only on (key, g)."""
        keys = game_keys(key, n_games)
        params, stride, pos, leader = _simulate(
            range_arrays(self), keys, self.n_agents, self.n_steps, MAX_DELAY
        )
        params = jax.tree.map(np.asarray, params)
        present = np.broadcast_to(params.present[:, None, :], np.asarray(leader).shape)
        scalars = ("spacing", "attraction", "max_turn", "noise", "wander")
        rates = ("switch_rate", "split_rate", "merge_rate")
        game_params = [
            {
                "present": int(params.present[g].sum()),
                "stride": int(stride[g]),
                "factions": int(params.factions[g]),
                **{f: round(float(getattr(params, f)[g]), 6) for f in scalars + rates},
                "delay": params.delay[g][params.present[g]].tolist(),
                "speed": params.speed[g][params.present[g]].round(4).tolist(),
            }
            for g in range(n_games)
        ]
        return tracks_to_dataset(
            pos,
            present,
            leader,
            np.asarray(stride),
            model=self.name,
            settings=self,
            seed_key=key,
            units="steps at unit speed",
            game_params=game_params,
        )


def _draw(r: RangeArrays, key: jax.Array, a: int) -> tuple[_Params, jax.Array]:
    """One game's settings from the ranges, and its recording stride."""
    ks = jax.random.split(key, 17)
    n = draw_int(r["present"], ks[0])
    present = jnp.arange(a) < n
    spread = draw_uniform(r["speed_spread"], ks[1])
    speed = draw_uniform(r["speed"], ks[2]) * (
        1 + spread * jax.random.uniform(ks[3], (a,), minval=-1.0)
    )
    params = _Params(
        present=present,
        priority=jnp.where(present, jax.random.uniform(ks[4], (a,)), jnp.inf),
        speed=speed,
        delay=draw_int(r["delay"], ks[5], (a,)),
        offset=jax.random.uniform(ks[6], (a,), minval=-1.0, maxval=1.0),
        spacing=draw_uniform(r["spacing"], ks[7]),
        attraction=draw_uniform(r["attraction"], ks[8]),
        max_turn=draw_uniform(r["max_turn"], ks[9]),
        noise=draw_uniform(r["noise"], ks[10]),
        wander=draw_uniform(r["wander"], ks[11]),
        switch_rate=draw_uniform(r["switch_rate"], ks[12]),
        split_rate=draw_uniform(r["split_rate"], ks[13]),
        merge_rate=draw_uniform(r["merge_rate"], ks[14]),
        factions=jnp.minimum(draw_int(r["factions"], ks[15]), n),
    )
    return params, draw_int(r["record_every"], ks[16])


def _pick_above(key: jax.Array, p: _Params, agents: jax.Array) -> jax.Array:
    """(A,) a uniform pick among the present agents ranked above each agent (-1: none)."""
    above = (p.priority[None, :] < p.priority[:, None]) & p.present[None, :]
    g = jax.random.gumbel(key, above.shape)
    pick = jnp.argmax(jnp.where(above, g, -jnp.inf), axis=-1)
    return jnp.where(above.any(-1), pick, -1).astype(jnp.int32)


def _start(key: jax.Array, p: _Params, history: int) -> _State:
    """A loose flock heading one way; the top `factions` ranks lead, others pick above."""
    a = p.present.shape[0]
    agents = jnp.arange(a)
    k_pos, k_head, k_lead, k_dir = jax.random.split(key, 4)
    rank = jnp.argsort(jnp.argsort(p.priority))
    radius = p.spacing * jnp.sqrt(jnp.maximum(p.present.sum(), 1.0))
    pos = jax.random.uniform(k_pos, (a, 2), minval=-1.0, maxval=1.0) * radius
    heading = jax.random.uniform(k_dir, (), minval=-np.pi, maxval=np.pi) + 0.2 * jax.random.normal(
        k_head, (a,)
    )
    initiator = (rank < p.factions) | ~p.present
    picked = _pick_above(k_lead, p, agents)
    leader = jnp.where(initiator | (picked < 0), agents, picked).astype(jnp.int32)
    return _State(
        pos=pos,
        heading=heading,
        history=jnp.broadcast_to(heading, (history, a)),
        leader=leader,
        t=jnp.int32(0),
    )


def _unit(h: jax.Array) -> jax.Array:
    return jnp.stack([jnp.cos(h), jnp.sin(h)], axis=-1)


def _wrap(x: jax.Array) -> jax.Array:
    return (x + np.pi) % (2 * np.pi) - np.pi


def _desired(s: _State, p: _Params) -> tuple[jax.Array, jax.Array]:
    """(A, 2) followers' desired direction (unnormalised) and (A,) their speed factor."""
    h_len = s.history.shape[0]
    lead = s.leader
    # The heading set now moves the agent next step, so a leader's move at t - tau_i is
    # the heading it set at t - tau_i + 1: the follower's move lags the leader's by tau_i.
    then = (s.t - p.delay + 1) % h_len
    delayed = s.history[then, lead]
    h_lead = s.heading[lead]
    place = (
        s.pos[lead]
        - p.spacing * _unit(h_lead)
        + (p.offset * p.spacing)[:, None] * _unit(h_lead + np.pi / 2)
    )
    to_place = place - s.pos
    want = _unit(delayed) + p.attraction * to_place / p.spacing
    # Bodies: push away from agents inside the minimum gap.
    gap = s.pos[:, None, :] - s.pos[None, :, :]
    dist = jnp.linalg.norm(gap, axis=-1)
    close = (
        (dist < _MIN_GAP_SHARE * p.spacing)
        & p.present[None, :]
        & ~jnp.eye(dist.shape[0], dtype=bool)
    )
    push = jnp.where(close[..., None], gap / jnp.maximum(dist, 1e-6)[..., None], 0.0).sum(1)
    behind = jnp.sum(to_place * _unit(s.heading), axis=-1) / p.spacing
    factor = jnp.clip(1.0 + _CATCH_UP_GAIN * behind, *_SPEED_FACTORS)
    return want + 2.0 * push, factor


def _step(p: _Params, s: _State, key: jax.Array) -> tuple[_State, tuple[jax.Array, jax.Array]]:
    """One step of every agent; returns the new state and (positions (A, 2), labels (A,))."""
    a = p.present.shape[0]
    agents = jnp.arange(a)
    k_noise, k_wander, k_ev, k_pick, k_split = jax.random.split(key, 5)
    initiator = s.leader == agents
    want, factor = _desired(s, p)
    target = jnp.arctan2(want[:, 1], want[:, 0])
    turn = jnp.clip(_wrap(target - s.heading), -p.max_turn, p.max_turn)
    turn = turn + p.noise * jax.random.normal(k_noise, (a,))
    wander = p.wander * jax.random.normal(k_wander, (a,))
    heading = _wrap(s.heading + jnp.where(initiator, wander, turn))
    speed = p.speed * jnp.where(initiator, 1.0, factor)
    pos = s.pos + jnp.where(p.present[:, None], speed[:, None] * _unit(heading), 0.0)
    # The hierarchy changes after the move, for the next step.
    u = jax.random.uniform(k_ev, (3, a))
    picked = _pick_above(k_pick, p, agents)
    has_above = picked >= 0
    switch = ~initiator & (u[0] < p.switch_rate) & has_above
    split = ~initiator & (u[1] < p.split_rate)
    merge = initiator & (u[2] < p.merge_rate) & has_above
    leader = jnp.where(switch | merge, picked, s.leader)
    leader = jnp.where(split | ~p.present, agents, leader).astype(jnp.int32)
    # A new initiator sets off a new way, so its faction separates.
    heading = jnp.where(
        split, _wrap(heading + jax.random.uniform(k_split, (a,), minval=-1.5, maxval=1.5)), heading
    )
    history = s.history.at[(s.t + 1) % s.history.shape[0]].set(heading)
    labels = jnp.where(p.present, s.leader, -1)
    new = _State(pos=pos, heading=heading, history=history, leader=leader, t=s.t + 1)
    return new, (s.pos, labels)


@partial(jax.jit, static_argnums=(2, 3, 4))
def _simulate(
    r: RangeArrays, keys: jax.Array, n_agents: int, n_steps: int, history: int
) -> tuple[_Params, jax.Array, jax.Array, jax.Array]:
    """G games in one program: their (G, ...) settings, (G,) strides, (G, S, A, 2)
    positions and (G, S, A) labels. keys: (G,) one per game."""

    def one(key: jax.Array) -> tuple[_Params, jax.Array, jax.Array, jax.Array]:
        k_draw, k0, k_run = jax.random.split(key, 3)
        p, stride = _draw(r, k_draw, n_agents)
        s0 = _start(k0, p, history)
        _, (pos, labels) = jax.lax.scan(partial(_step, p), s0, jax.random.split(k_run, n_steps))
        return p, stride, pos, labels

    return jax.vmap(one)(keys)
