"""`LeaderFollowerGraph`: one weight matrix with its pruned leaders (convenience wrapper)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np

from lfg.errors import LfgError
from lfg.graph.export import node_kinds, node_names, to_json, to_networkx
from lfg.graph.inference import followers_count, most_influential_leader, ultimate_goal
from lfg.graph.marginals import edge_marginals
from lfg.graph.prune import prune
from lfg.graph.validate import validate_leader, validate_weights

__all__ = ["LeaderFollowerGraph"]


@dataclass(frozen=True, eq=False)
class LeaderFollowerGraph:
    """One game's graph (no batch dimension); fields are checked on construction.

    Attributes:
        w: (A, A + M) leadership scores.
        leader: (A,) int32 pruned leader columns, or None.
        marginals: (A, A + M) edge marginals, or None.
        kinds: (A + M,) "agent" / "robot" / "goal".
        names: (A + M,) unique node labels.
    """

    w: np.ndarray
    leader: np.ndarray | None = None
    marginals: np.ndarray | None = None
    kinds: tuple[str, ...] | None = None
    names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        w = validate_weights(self.w)
        if w.ndim != 2:
            raise LfgError("w", f"expected one (A, A + M) matrix, got shape {w.shape}")
        n_agents, n_goals = w.shape[0], w.shape[1] - w.shape[0]
        lead = self.leader
        if lead is not None:
            lead = validate_leader(lead, n_agents, n_goals)
            if lead.shape != (n_agents,):
                raise LfgError("leader", f"expected shape ({n_agents},), got {lead.shape}")
        marg = self.marginals
        if marg is not None:
            marg = np.asarray(marg)
            if marg.shape != w.shape:
                raise LfgError("marginals", f"expected shape {w.shape}, got {marg.shape}")
        kinds = node_kinds(self.kinds, n_agents, n_goals)
        object.__setattr__(self, "w", w)
        object.__setattr__(self, "leader", lead)
        object.__setattr__(self, "marginals", marg)
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "names", node_names(self.names, kinds, n_agents))

    @classmethod
    def from_weights(
        cls,
        w: Any,
        method: str = "greedy",
        marginals: bool = False,
        kinds: Sequence[str] | None = None,
        names: Sequence[str] | None = None,
    ) -> LeaderFollowerGraph:
        """Prune `w` (A, A + M) with `method`, optionally computing edge marginals."""
        return cls(
            w=w,
            leader=prune(w, method),
            marginals=edge_marginals(w) if marginals else None,
            kinds=kinds,
            names=names,
        )

    @property
    def n_agents(self) -> int:
        return int(self.w.shape[0])

    @property
    def n_goals(self) -> int:
        return int(self.w.shape[1] - self.w.shape[0])

    @property
    def robots(self) -> tuple[int, ...]:
        """Indices of agents of kind "robot"."""
        return tuple(i for i, k in enumerate(self.kinds[: self.n_agents]) if k == "robot")

    def _leader(self) -> np.ndarray:
        if self.leader is None:
            raise LfgError("leader", "this graph has no pruned leaders; use from_weights")
        return self.leader

    def goals(self) -> np.ndarray:
        """(A,) int32 ultimate goal index of each agent."""
        return ultimate_goal(self._leader(), self.n_agents)

    def followers(self, transitive: bool = True) -> np.ndarray:
        """(A,) int32 follower counts."""
        return followers_count(self._leader(), self.n_agents, transitive)

    def most_influential(
        self,
        transitive: bool = True,
        exclude_goal: int | None = None,
        exclude: Sequence[int] | None = None,
        min_followers: int = 0,
    ) -> int:
        """`most_influential_leader` with ties broken by weight; `exclude` defaults to robots."""
        return int(
            most_influential_leader(
                self._leader(),
                self.n_agents,
                transitive=transitive,
                exclude_goal=exclude_goal,
                exclude=self.robots if exclude is None else exclude,
                w=self.w,
                min_followers=min_followers,
            )
        )

    def to_networkx(self) -> nx.DiGraph:
        """See `lfg.graph.to_networkx`."""
        return to_networkx(self.w, self.leader, self.kinds, self.names)

    def to_json(self) -> dict[str, Any]:
        """See `lfg.graph.to_json`."""
        return to_json(self.w, self.leader, self.kinds, self.names)
