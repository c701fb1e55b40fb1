"""Walking statistics of real or simulated people, measured the same way on both.

`Tracks` holds positions on a regular clock in metres (NaN where a person is absent) and
who walks together. `tracks_from_scene` reads an ETH/UCY scene; `tracks_from_trajectory`
converts simulated games with lfg's human scale (`HumanScale`: a step is 1/15 s, a unit is
1.3/15 m, so a simulated human walks at 1.3 m/s and its body is 0.5 m wide). The samples
(`turn_samples`, `pair_samples`) are what `lfg.experiments.fit_humans` fits the human model
to; docs/humans-fit.md explains what is measured and why.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfg.data.eth_ucy import (
    ANNOTATION_SECONDS,
    WALKING_SPEED,
    _frame_step,
    read_groups,
    read_obsmat,
)
from lfg.errors import LfgError


@dataclass(frozen=True)
class HumanScale:
    """How lfg's units map to metres and seconds.

    A step lasts `step_seconds` (the browser game's 15 ticks a second) and a simulated human
    walks 1 unit a step, so one unit is `walking_speed * step_seconds` metres.
    """

    step_seconds: float = 1.0 / 15.0
    walking_speed: float = WALKING_SPEED

    @property
    def metres_per_unit(self) -> float:
        return self.walking_speed * self.step_seconds

    def units(self, metres: float) -> float:
        return metres / self.metres_per_unit

    def metres(self, units: float) -> float:
        return units * self.metres_per_unit


@dataclass(frozen=True)
class Tracks:
    """People's positions on a regular clock.

    Attributes (T samples, P people):
        pos: (T, P, 2) float64 metres, NaN where the person is absent.
        dt: seconds between samples.
        group: (P,) int group id (people walking together share it), -1 alone; or None.
        leader: (T, P) int the person each one follows at each sample, -1 none; or None.
            Either `group` or `leader` says who walks together.
        name: where the tracks came from.
    """

    pos: np.ndarray
    dt: float
    group: np.ndarray | None = None
    leader: np.ndarray | None = None
    name: str = ""

    def together(self, t: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """bool per (t, i, j): i and j walk together (same group, or one follows the other)."""
        if self.group is not None:
            return (self.group[i] >= 0) & (self.group[i] == self.group[j])
        if self.leader is not None:
            return (self.leader[t, i] == j) | (self.leader[t, j] == i)
        return np.zeros(np.shape(i), bool)


def tracks_from_scene(scene_dir: str | Path) -> Tracks:
    """One ETH/UCY scene folder (obsmat.txt, groups.txt) as `Tracks` at 0.4 s."""
    scene = Path(scene_dir)
    if not scene.is_dir():
        raise LfgError("scene_dir", f"{scene} is not a directory")
    obs = read_obsmat(scene / "obsmat.txt")
    step = _frame_step(obs)
    frames = np.round((obs[:, 0] - obs[:, 0].min()) / step).astype(np.int64)
    ids, col = np.unique(obs[:, 1].astype(np.int64), return_inverse=True)
    pos = np.full((int(frames.max()) + 1, len(ids), 2), np.nan)
    pos[frames, col] = obs[:, 2:4]
    group = np.full(len(ids), -1, np.int64)
    index = {int(p): k for k, p in enumerate(ids)}
    for g, members in enumerate(read_groups(scene / "groups.txt")):
        for p in members:
            if p in index:
                group[index[p]] = g
    return Tracks(pos=pos, dt=ANNOTATION_SECONDS, group=group, name=scene.name)


def tracks_from_trajectory(
    agent_pos: np.ndarray,
    length: np.ndarray,
    leader: np.ndarray | None = None,
    every: int = 6,
    scale: HumanScale | None = None,
    agents: slice = slice(None),
) -> list[Tracks]:
    """Simulated games as `Tracks`, one per game, sampled every `every` steps (6 steps of
    1/15 s = 0.4 s, the ETH/UCY clock).

    agent_pos: (R, A, 2, G) recorded positions (a `Trajectory`'s, batch last); length: (G,);
    leader: (R, A, G) ground-truth leader columns (agents first), to mark who follows whom.
    agents: which agents are people (e.g. slice(0, n_humans) to leave out the robot).
    """
    scale = scale or HumanScale()
    pos = np.asarray(agent_pos, np.float64)[:, agents]
    out = []
    idx = np.arange(pos.shape[1])
    for g in range(pos.shape[-1]):
        n = int(length[g])
        p = pos[:n:every, :, :, g] * scale.metres_per_unit
        lead = None
        if leader is not None:
            lead = np.asarray(leader)[:n:every, agents, g].astype(np.int64)
            lead = np.where(np.isin(lead, idx), lead, -1)
        out.append(Tracks(pos=p, dt=every * scale.step_seconds, leader=lead, name=f"game {g}"))
    return out


def _headings(pos: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(T, P) heading angle and speed (m/s) from central differences (NaN at the ends)."""
    v = np.full_like(pos, np.nan)
    v[1:-1] = (pos[2:] - pos[:-2]) / (2 * dt)
    return np.arctan2(v[..., 1], v[..., 0]), np.hypot(v[..., 0], v[..., 1])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class TurnSamples:
    """Each moving person's turn over `horizon` seconds and its neighbours at the start.

    turn: (N,) radians, positive = counter-clockwise. For the K (sample, neighbour) pairs:
    seg: (K,) index of the sample; dist: (K,) metres; sin_rel: (K,) sin(heading_j -
    heading_i), i.e. > 0 when the neighbour heads to i's left.
    """

    turn: np.ndarray
    seg: np.ndarray
    dist: np.ndarray
    sin_rel: np.ndarray

    def pull(self, range_m: float) -> np.ndarray:
        """(N,) sum over neighbours of exp(-d / range) sin(heading_j - heading_i)."""
        w = np.exp(-self.dist / range_m) * self.sin_rel
        return np.bincount(self.seg, weights=w, minlength=len(self.turn))

    @staticmethod
    def concat(parts: list[TurnSamples]) -> TurnSamples:
        off = np.cumsum([0] + [len(p.turn) for p in parts[:-1]])
        return TurnSamples(
            turn=np.concatenate([p.turn for p in parts]),
            seg=np.concatenate([p.seg + o for p, o in zip(parts, off, strict=True)]),
            dist=np.concatenate([p.dist for p in parts]),
            sin_rel=np.concatenate([p.sin_rel for p in parts]),
        )


def turn_samples(
    tr: Tracks,
    horizon: float = 1.2,
    min_speed: float = 0.4,
    max_dist: float = 10.0,
    exclude_together: bool = True,
) -> TurnSamples:
    """How people turn, and who is around them when they start to (see `TurnSamples`).

    A sample is a person moving faster than `min_speed` m/s at time t and at t + horizon;
    neighbours are the other moving people within `max_dist` m at t, leaving out those
    walking with the person when `exclude_together`.
    """
    k = max(1, int(round(horizon / tr.dt)))
    ang, spd = _headings(tr.pos, tr.dt)
    turn, seg, dist, sin_rel = [], [], [], []
    n = 0
    for t in range(1, len(ang) - k - 1):
        moving = spd[t] > min_speed
        ok = np.where(moving & (spd[t + k] > min_speed))[0]
        if ok.size == 0:
            continue
        nb = np.where(moving)[0]
        d = tr.pos[t][ok][:, None] - tr.pos[t][nb][None]
        dd = np.hypot(d[..., 0], d[..., 1])
        ii, jj = np.meshgrid(ok, nb, indexing="ij")
        keep = (ii != jj) & (dd < max_dist)
        if exclude_together:
            keep &= ~tr.together(np.full(ii.shape, t), ii, jj)
        a, b = np.nonzero(keep)
        turn.append(_wrap(ang[t + k, ok] - ang[t, ok]))
        seg.append(a + n)
        dist.append(dd[a, b])
        sin_rel.append(np.sin(ang[t, nb[b]] - ang[t, ok[a]]))
        n += ok.size
    if n == 0:
        z = np.zeros(0)
        return TurnSamples(z, np.zeros(0, np.int64), z, z)
    return TurnSamples(
        np.concatenate(turn), np.concatenate(seg), np.concatenate(dist), np.concatenate(sin_rel)
    )


@dataclass(frozen=True)
class PairSamples:
    """Ordered pairs (i, j) at one time where j is ahead of i and not coming towards it.

    dist: (K,) metres; align: (K,) cos(heading_i, heading_j); together: (K,) bool, i and j
    walk together.
    """

    dist: np.ndarray
    align: np.ndarray
    together: np.ndarray

    @staticmethod
    def concat(parts: list[PairSamples]) -> PairSamples:
        return PairSamples(
            *(
                np.concatenate([getattr(p, f) for p in parts])
                for f in PairSamples.__dataclass_fields__
            )
        )


def pair_samples(
    tr: Tracks,
    min_speed: float = 0.4,
    front_cos: float = 0.5,
    approach_cos: float = 0.0,
    max_dist: float = 10.0,
) -> PairSamples:
    """Every pair that the follow rule's fixed conditions admit: both moving, j in front of
    i (cos(heading_i, q_j - q_i) > front_cos) and not approaching it (cos(heading_j,
    q_j - q_i) >= approach_cos), within `max_dist` m."""
    ang, spd = _headings(tr.pos, tr.dt)
    dist, align, together = [], [], []
    for t in range(1, len(ang) - 1):
        nb = np.where(spd[t] > min_speed)[0]
        if nb.size < 2:
            continue
        rel = tr.pos[t][nb][None] - tr.pos[t][nb][:, None]  # [i, j]: from i to j
        dd = np.hypot(rel[..., 0], rel[..., 1])
        hx, hy = np.cos(ang[t, nb]), np.sin(ang[t, nb])
        with np.errstate(invalid="ignore", divide="ignore"):
            front = (rel[..., 0] * hx[:, None] + rel[..., 1] * hy[:, None]) / dd
            away = (rel[..., 0] * hx[None] + rel[..., 1] * hy[None]) / dd
        al = hx[:, None] * hx[None] + hy[:, None] * hy[None]
        ii, jj = np.meshgrid(nb, nb, indexing="ij")
        keep = (ii != jj) & (dd < max_dist) & (front > front_cos) & (away >= approach_cos)
        a, b = np.nonzero(keep)
        dist.append(dd[a, b])
        align.append(al[a, b])
        together.append(tr.together(np.full(a.shape, t), nb[a], nb[b]))
    if not dist:
        z = np.zeros(0)
        return PairSamples(z, z, np.zeros(0, bool))
    return PairSamples(np.concatenate(dist), np.concatenate(align), np.concatenate(together))


def exit_agreement(tr: Tracks, near: float = 3.0) -> dict[str, float]:
    """How often two people leave by the same side of the scene.

    Each person's entry and exit is the side of the tracks' bounding box nearest its first
    and last position. Returns the share of pairs walking together (`group`) that leave by
    the same side, and the same share for strangers who entered by the same side and came
    within `near` metres of each other, with both pair counts.
    """
    if tr.group is None:
        raise LfgError("tracks", "exit agreement needs groups (real scenes)")
    present = ~np.isnan(tr.pos[..., 0])
    people = np.where(present.any(axis=0))[0]
    first = np.array([tr.pos[np.argmax(present[:, p]), p] for p in people])
    last = np.array([tr.pos[len(present) - 1 - np.argmax(present[::-1, p]), p] for p in people])
    lo, hi = np.nanmin(tr.pos.reshape(-1, 2), 0), np.nanmax(tr.pos.reshape(-1, 2), 0)

    def side(e: np.ndarray) -> np.ndarray:
        d = np.stack([e[:, 0] - lo[0], hi[0] - e[:, 0], e[:, 1] - lo[1], hi[1] - e[:, 1]], 1)
        return d.argmin(axis=1)

    entry, exit_ = side(first), side(last)
    grp = tr.group[people]
    same_group, same_stranger = [], []
    for a in range(len(people)):
        for b in range(a + 1, len(people)):
            both = present[:, people[a]] & present[:, people[b]]
            if both.sum() < 3:
                continue
            if grp[a] >= 0 and grp[a] == grp[b]:
                same_group.append(exit_[a] == exit_[b])
                continue
            gap = tr.pos[both, people[a]] - tr.pos[both, people[b]]
            if np.hypot(gap[:, 0], gap[:, 1]).min() < near and entry[a] == entry[b]:
                same_stranger.append(exit_[a] == exit_[b])
    return {
        "together": float(np.mean(same_group)) if same_group else float("nan"),
        "n_together": len(same_group),
        "strangers": float(np.mean(same_stranger)) if same_stranger else float("nan"),
        "n_strangers": len(same_stranger),
    }
