"""The lobby: waiting participants grouped into teams, and balanced leader assignment.

Paper Sec. III-A: pairs of participants get pre-assigned leaders (another agent or a
goal), and data is collected from every leader configuration equally. Here every game of
a study takes the configuration (of `enumerate_leader_configs` over its humans and goals)
that the study has used least so far, counted in the database, so the balance holds across
server restarts. Humans are never assigned the robot as leader; the robot has none (-1).
"""

from __future__ import annotations

import random
from collections import OrderedDict
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from lfg.humans.leaders import check_leaders, enumerate_leader_configs

# Above this many humans enumeration is too large; leaders are drawn at random instead.
ENUMERATE_MAX_HUMANS = 5


@lru_cache(maxsize=32)
def leader_configs(n_humans: int, n_goals: int) -> np.ndarray | None:
    """(C, H) every valid assignment over humans and goals (columns: humans, then goals)."""
    if n_humans > ENUMERATE_MAX_HUMANS:
        return None
    out = enumerate_leader_configs(n_humans, n_goals)
    out.setflags(write=False)
    return out


def to_agent_columns(humans_leader: np.ndarray, n_humans: int, has_robot: bool) -> np.ndarray:
    """(A,) leader columns of all agents: goal columns shift past the robot; robot -1."""
    lead = np.asarray(humans_leader, np.int32)
    lead = np.where(lead >= n_humans, lead + int(has_robot), lead)
    if has_robot:
        lead = np.concatenate([lead, np.array([-1], np.int32)])
    return lead.astype(np.int32)


def choose_leaders(
    counts: dict[int, int], n_humans: int, n_goals: int, rng: random.Random
) -> tuple[int, np.ndarray]:
    """(configuration index, (H,) leaders): the least-used configuration, ties at random.

    With too many humans to enumerate, a uniformly random valid assignment (index -1).
    """
    configs = leader_configs(n_humans, n_goals)
    if configs is None:
        n = n_humans + n_goals
        while True:
            draw = [rng.choice([c for c in range(n) if c != i]) for i in range(n_humans)]
            try:
                return -1, check_leaders(np.array(draw), n_humans, n_goals)
            except ValueError:
                continue
    least = min(counts.get(i, 0) for i in range(len(configs)))
    ties = [i for i in range(len(configs)) if counts.get(i, 0) == least]
    i = rng.choice(ties)
    return i, configs[i].copy()


@dataclass
class Waiter:
    pid: int
    conn: Any
    since: float


class Lobby:
    """Participants waiting for a team, per study, in arrival order."""

    def __init__(self) -> None:
        self.waiting: dict[str, OrderedDict[int, Waiter]] = {}

    def add(self, study: str, pid: int, conn: Any, now: float) -> Waiter | None:
        """Queue a participant; return the waiter it replaces (same token, older tab)."""
        q = self.waiting.setdefault(study, OrderedDict())
        old = q.pop(pid, None)
        q[pid] = Waiter(pid, conn, old.since if old is not None else now)
        return old

    def remove(self, study: str, pid: int, conn: Any = None) -> None:
        """Dequeue `pid` (only if still held by `conn`, when given)."""
        q = self.waiting.get(study)
        if q is None or pid not in q:
            return
        if conn is None or q[pid].conn is conn:
            del q[pid]

    def count(self, study: str) -> int:
        return len(self.waiting.get(study, ()))

    def pop_team(self, study: str, size: int) -> list[Waiter] | None:
        """The `size` longest-waiting participants, or None if too few wait."""
        q = self.waiting.get(study)
        if q is None or len(q) < size:
            return None
        return [q.popitem(last=False)[1] for _ in range(size)]

    def expired(self, now: float, timeout: float) -> list[tuple[str, Waiter]]:
        """Remove and return everyone who waited longer than `timeout`."""
        out = []
        for study, q in self.waiting.items():
            for pid in [p for p, w in q.items() if now - w.since > timeout]:
                out.append((study, q.pop(pid)))
        return out

    def all(self) -> list[tuple[str, Waiter]]:
        return [(s, w) for s, q in self.waiting.items() for w in q.values()]
