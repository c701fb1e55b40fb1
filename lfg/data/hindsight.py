"""Hindsight leader labels for unlabelled recordings (real pedestrians, imported teams).

Real data has no ground-truth leaders (`leader` is -1 everywhere), but a recording shows
afterwards where each person went and who walked with whom. `hindsight_labels` turns that
into training labels for the leadership model (`lfg train --finetune`):

- **Destination.** A person who leaves the scene inside their game (absent at the game's
  last valid step) went to the goal nearest to their last present position (`destination_goals`;
  the same rule as the real-data goal accuracy of `lfg.experiments.eval_real`). People
  still in the scene at the end have no known destination.
- **Groups** (`meta["groups"]`, lists of agent indices per game). At step t, a group
  member's leader is the nearest other member present *ahead* of it: at least
  `ahead_min` units along its heading, the direction of its displacement over the next
  `heading_steps` steps. A member with nobody ahead leads the group: its label is its
  destination. This is the rule the simulated humans follow too (a leader walks in front,
  `lfg.humans.leaders.FollowRule.keep_front_cos`); the data cannot say more.
- Everything else (unknown destination, standing still, absent) is -1: no label.

Labels use the dataset's column convention: agents [0, A), then goals [A, A + M).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from lfg.data.dataset import UNKNOWN_LEADER, Dataset
from lfg.errors import LfgError, check_int

__all__ = ["HindsightLabels", "destination_goals", "hindsight_labels"]


@dataclass(frozen=True)
class HindsightLabels:
    """How hindsight labels are made (see the module docstring).

    Attributes:
        groups: label group members by who walks ahead (True), or only destinations.
        heading_steps: steps ahead over which a member's heading is measured.
        ahead_min: units along the heading another member must be ahead by.
        min_speed: units per step below which a member's heading is undefined (no label).
    """

    groups: bool = True
    heading_steps: int = 10
    ahead_min: float = 1.0
    min_speed: float = 0.2

    def __post_init__(self) -> None:
        object.__setattr__(self, "heading_steps", check_int(self.heading_steps, "heading_steps"))
        for name in ("ahead_min", "min_speed"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v >= 0):
                raise LfgError(name, f"must be a finite number >= 0, got {v!r}")


def destination_goals(ds: Dataset) -> np.ndarray:
    """(G, A) int64 goal index each person leaves by; -1 if unknown.

    A person leaves at their last present valid step if they are absent at the game's last
    valid step; their exit goal is the goal nearest to where they were last seen.
    """
    out = np.full((ds.n_games, ds.n_agents), -1, np.int64)
    if ds.n_goals == 0:
        return out
    pv = ds.agent_present.astype(bool) & ds.valid[:, :, None]  # (G, T, A)
    seen = pv.any(axis=1)
    t_exit = ds.n_steps - 1 - np.argmax(pv[:, ::-1], axis=1)  # (G, A)
    at_end = pv[np.arange(ds.n_games), ds.length - 1]
    gg, ii = np.nonzero(seen & ~at_end)
    exit_pos = ds.agent_pos[gg, t_exit[gg, ii], ii]  # (K, 2)
    out[gg, ii] = np.linalg.norm(ds.goal_pos[gg] - exit_pos[:, None], axis=-1).argmin(axis=-1)
    return out


def _group_leaders(ds: Dataset, g: int, cfg: HindsightLabels) -> np.ndarray:
    """(T, A) int: the member ahead each group member follows (-1 none, -2 leads/unknown)."""
    t_n, a = ds.n_steps, ds.n_agents
    out = np.full((t_n, a), -1, np.int64)
    pos = ds.agent_pos[g].astype(np.float64)  # (T, A, 2)
    pv = ds.agent_present[g].astype(bool) & ds.valid[g][:, None]
    h = cfg.heading_steps
    # Heading: displacement over the next h steps, kept inside the agent's own track (near
    # its end the window slides back), so positions held after leaving are never read.
    first = np.argmax(pv, axis=0)  # (A,)
    last = t_n - 1 - np.argmax(pv[::-1], axis=0)
    hi = np.minimum(np.arange(t_n)[:, None] + h, last[None])  # (T, A)
    lo = np.maximum(np.minimum(hi - h, np.arange(t_n)[:, None]), first[None])
    cols = np.arange(a)[None]
    heading_all = pos[hi, cols] - pos[lo, cols]  # (T, A, 2)
    speed_all = np.linalg.norm(heading_all, axis=-1) / np.maximum(hi - lo, 1)
    for grp in ds.meta.get("groups", [[]] * ds.n_games)[g]:
        grp = np.asarray(grp, np.int64)
        if len(grp) < 2:
            continue
        p = pos[:, grp]  # (T, K, 2)
        heading, speed = heading_all[:, grp], speed_all[:, grp]
        unit = heading / np.maximum(np.linalg.norm(heading, axis=-1, keepdims=True), 1e-9)
        rel = p[:, None, :, :] - p[:, :, None, :]  # (T, K follower, K other, 2)
        along = np.einsum("tkjd,tkd->tkj", rel, unit)
        dist = np.linalg.norm(rel, axis=-1)
        both = pv[:, grp][:, :, None] & pv[:, grp][:, None, :]
        ok = both & (along >= cfg.ahead_min) & ~np.eye(len(grp), dtype=bool)[None]
        nearest = np.where(ok, dist, np.inf).argmin(axis=-1)  # (T, K)
        moving = pv[:, grp] & (speed >= cfg.min_speed)
        lead = np.where(ok.any(axis=-1), grp[nearest], -2)
        out[:, grp] = np.where(moving, lead, -1)
    return out


def hindsight_labels(ds: Dataset, settings: HindsightLabels | None = None) -> Dataset:
    """`ds` with `leader` (G, T, A) int16 set from where people went and whom they walked
    behind (module docstring); agent positions and everything else unchanged."""
    cfg = settings or HindsightLabels()
    if not isinstance(ds, Dataset):
        raise LfgError("data", f"expected a Dataset, got {type(ds).__name__}")
    a = ds.n_agents
    dest = destination_goals(ds)  # (G, A)
    pv = ds.agent_present.astype(bool) & ds.valid[:, :, None]
    goal_col = np.where(dest >= 0, a + dest, UNKNOWN_LEADER)  # (G, A)
    label = np.where(pv, goal_col[:, None, :], UNKNOWN_LEADER).astype(np.int64)
    if cfg.groups and ds.meta.get("groups"):
        for g in range(ds.n_games):
            grp = _group_leaders(ds, g, cfg)  # (T, A)
            in_group = grp != -1
            # Ahead of a member: follow them; leading the group: own destination (set).
            label[g] = np.where(in_group & (grp >= 0), grp, label[g])
            # Group members standing still have no heading, hence no label.
            members = np.zeros(a, bool)
            for grp_ids in ds.meta["groups"][g]:
                members[np.asarray(grp_ids, np.int64)] = True
            label[g] = np.where(members[None] & ~in_group, UNKNOWN_LEADER, label[g])
    meta = dict(ds.meta)
    meta["labels"] = "hindsight"
    return replace(ds, leader=label.astype(np.int16), meta=meta)
