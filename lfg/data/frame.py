"""One frame for motion of any scale and frame rate: spacings and speeds, not units.

A flock recorded in body lengths at 25 Hz and a crowd in metres at 2.5 Hz look nothing alike
to a model that reads raw displacements. `to_frame` maps every game to one frame:

- space: one scale per game (the aspect is kept), so that the game's median
  nearest-neighbour distance becomes `Frame.spacing` units, centred on `Frame.centre`;
- time: positions are interpolated linearly onto a new step, so that the game's median
  moving speed becomes `Frame.speed` units a step.

Both medians are over the present agents of the game's recorded steps; the speed ignores
frames slower than `MOVING_FRACTION` of the 95th-percentile speed (standing, jitter), as
the trajectory importer does. A resampled step is present when the agent is present at
both recorded steps around it; labels and goal states come from the nearest earlier step.
Chosen over per-feature scaling inside the model because it leaves the model, its
streaming and the planner untouched; the frame is recorded in `meta["frame"]`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from lfg.data.dataset import UNKNOWN_LEADER, Dataset
from lfg.errors import LfgError

__all__ = ["MOVING_FRACTION", "Frame", "game_scales", "nearest_distances", "to_frame"]

MOVING_FRACTION = 0.05


@dataclass(frozen=True)
class Frame:
    """The target frame.

    Attributes:
        spacing: units of the median nearest-neighbour distance (> 0). 4 puts a
            neighbour four steps of walking away: the recorded flocks and crowds of
            `lfg.data.movement` cross a spacing in 1.5-4 frames, so 4 resamples them at
            about their own rate, where a finer frame would only interpolate.
        speed: units a step of the median moving agent (> 0); 1 as in the game.
        centre: where a game's mean position goes (the middle of the 500 x 500 plane).
        max_steps: the most resampled steps a game may have (a bound on memory).
    """

    spacing: float = 4.0
    speed: float = 1.0
    centre: tuple[float, float] = (250.0, 250.0)
    max_steps: int = 20_000

    def __post_init__(self) -> None:
        for name in ("spacing", "speed"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise LfgError(name, f"must be a number > 0, got {v!r}")
        if not (isinstance(self.max_steps, int) and self.max_steps >= 2):
            raise LfgError("max_steps", f"must be an integer >= 2, got {self.max_steps!r}")


def nearest_distances(ds: Dataset, g: int, max_steps: int | None = None) -> np.ndarray:
    """(N,) every present agent's distance to its nearest present neighbour, over the
    recorded steps of game g (at most `max_steps` evenly spread ones)."""
    n = int(ds.length[g])
    ks = np.arange(n)
    if max_steps is not None and n > max_steps:
        ks = np.unique(np.linspace(0, n - 1, max_steps).astype(np.int64))
    pos = ds.agent_pos[g, ks].astype(np.float64)
    here = ds.agent_present[g, ks].astype(bool)
    d = np.linalg.norm(pos[:, :, None] - pos[:, None, :], axis=-1)
    pair = here[:, :, None] & here[:, None, :] & ~np.eye(ds.n_agents, dtype=bool)
    d = np.where(pair, d, np.inf).min(axis=-1)
    return d[here & np.isfinite(d)]


def game_scales(ds: Dataset) -> tuple[np.ndarray, np.ndarray]:
    """(G,) median nearest-neighbour distance and (G,) median moving speed a recorded step
    of each game, in the data's units (NaN where undefined: fewer than 2 agents present
    at once, nobody moving)."""
    spacing = np.full(ds.n_games, np.nan)
    speed = np.full(ds.n_games, np.nan)
    for g in range(ds.n_games):
        d = nearest_distances(ds, g)
        if d.size:
            spacing[g] = np.median(d)
        n = int(ds.length[g])
        here = ds.agent_present[g, :n].astype(bool)
        both = here[1:] & here[:-1]
        v = np.linalg.norm(np.diff(ds.agent_pos[g, :n].astype(np.float64), axis=0), axis=-1)
        v = v[both]
        if v.size and np.percentile(v, 95) > 0:
            speed[g] = np.median(v[v >= MOVING_FRACTION * np.percentile(v, 95)])
    return spacing, speed


def to_frame(ds: Dataset, frame: Frame | None = None, drop_undefined: bool = False) -> Dataset:
    """`ds` with every game in `frame` (module docstring); `meta["frame"]` records it and
    `meta["frame_games"]` each game's scale, step (recorded steps per new step) and offset.

    drop_undefined: leave out the games without a spacing or a speed (below) instead of
        raising; `meta["frame_dropped"]` lists their indices in `ds`.

    Raises:
        LfgError("agent_pos", ...) naming the game when its spacing or speed is undefined
        or zero (a single agent, everyone in one place, nobody moving), and
        LfgError("max_steps", ...) when a game would resample to more steps than allowed.
    """
    frame = frame or Frame()
    spacing, speed = game_scales(ds)
    dropped: list[int] = []
    if drop_undefined:
        ok = (spacing > 0) & (speed > 0)
        dropped = np.flatnonzero(~ok).tolist()
        if ok.any() and dropped:
            ds = ds.select(np.flatnonzero(ok))
            spacing, speed = spacing[ok], speed[ok]
    for g in range(ds.n_games):
        if not spacing[g] > 0:
            why = "no two agents present at once" if np.isnan(spacing[g]) else "agents overlap"
            raise LfgError("agent_pos", f"game {g}: no spacing to scale by ({why})")
        if not speed[g] > 0:
            raise LfgError("agent_pos", f"game {g}: nobody moves, so no speed to scale by")
    scale = frame.spacing / spacing
    step = frame.speed / (speed * scale)  # recorded steps per new step
    length = np.floor((ds.length - 1) / step).astype(np.int64) + 1
    if length.max() > frame.max_steps:
        g = int(length.argmax())
        raise LfgError(
            "max_steps",
            f"game {g} would have {int(length[g])} steps (> {frame.max_steps}): its agents "
            f"move {speed[g]:.3g} units a step at a spacing of {spacing[g]:.3g}",
        )
    t = int(length.max())
    g_n, a, m = ds.n_games, ds.n_agents, ds.n_goals
    pos = np.empty((g_n, t, a, 2), np.float32)
    present = np.zeros((g_n, t, a), bool)
    leader = np.full((g_n, t, a), UNKNOWN_LEADER, np.int16)
    alive = np.zeros((g_n, t, m), bool)
    goal_pos = np.empty_like(ds.goal_pos)
    per_game = []
    for g in range(g_n):
        n, k = int(ds.length[g]), int(length[g])
        tau = np.minimum(np.arange(t) * step[g], n - 1)  # past the end: the last step
        lo = np.floor(tau).astype(np.int64)
        hi = np.minimum(lo + 1, n - 1)
        frac = (tau - lo)[:, None, None]
        here = ds.agent_present[g, :n].astype(bool)
        mean = ds.agent_pos[g, :n][here].astype(np.float64).mean(axis=0)
        offset = np.asarray(frame.centre) - scale[g] * mean
        raw = ds.agent_pos[g].astype(np.float64)
        xy = (1 - frac) * raw[lo] + frac * raw[hi]
        pos[g] = scale[g] * xy + offset
        present[g] = here[lo] & here[hi]
        leader[g] = np.where(present[g], ds.leader[g, lo], UNKNOWN_LEADER)
        alive[g] = ds.goal_alive[g, lo]
        goal_pos[g] = scale[g] * ds.goal_pos[g] + offset
        present[g, k:] = present[g, k - 1]
        per_game.append(
            {"scale": float(scale[g]), "step": float(step[g]), "offset": offset.tolist()}
        )
    meta = {**ds.meta, "frame": asdict(frame), "frame_games": per_game}
    if drop_undefined:
        meta["frame_dropped"] = dropped
    out = replace(
        ds,
        agent_pos=pos,
        agent_present=present,
        goal_pos=goal_pos.astype(np.float32),
        goal_alive=alive,
        leader=leader,
        action=np.full((g_n, t, a), -1, np.int8),
        length=length.astype(np.int32),
        meta=meta,
    )
    out.validate()
    return out
