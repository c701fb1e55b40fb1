"""The researcher's live view of a running game: its leader-follower graph, every tick.

The graph is lfg's online graph (`lfg.graph.OnlineGraph`) over the positions the server
steps, started when someone first watches the game (its scores warm up from there), so
unwatched games cost nothing. `live_summary` and `watch` are the JSON of
GET /api/admin/live and GET /api/admin/live/{id}.
"""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Any

import numpy as np

from lfg.graph import OnlineGraph
from lfg.web.robots import leadership_model

if TYPE_CHECKING:
    from lfg.web.live_game import LiveGame


class LiveGraph:
    """The online leader-follower graph of one live game.

    Args:
        model: the leadership model (a shipped name or a checkpoint path).
        goal_pos: (M, 2) goal positions. n_agents: agents of the game, robot included.
    """

    def __init__(self, model: str, goal_pos: Any, n_agents: int) -> None:
        goals = np.asarray(goal_pos, np.float32)[None]
        self.graph = OnlineGraph.start(leadership_model(model), goals, n_agents)
        self.model = model

    def update(self, pos: Any, alive: Any) -> None:
        """Consume one tick: pos (A, 2) agent positions, alive (M,) goals not captured."""
        p = np.asarray(pos, np.float32)[None]
        self.graph = self.graph.update(p, None, np.asarray(alive, bool)[None])

    def edges(self) -> list[dict[str, Any]]:
        """The greedy graph G*'s edges: follower -> leader column (agents, then goals)."""
        leader = np.asarray(self.graph.leader[0])
        w = np.asarray(self.graph.w[0])
        return [
            {"from": i, "to": int(j), "score": round(float(w[i, j]), 3)}
            for i, j in enumerate(leader)
            if j >= 0
        ]

    def snapshot(self) -> dict[str, Any]:
        """The graph as JSON: edges, every agent's ultimate goal, the most influential."""
        return {
            "model": self.model,
            "steps": int(self.graph.steps),
            "edges": self.edges(),
            "goal": np.asarray(self.graph.goal[0]).tolist(),
            "influential": int(self.graph.influential[0]),
        }


def live_summary(g: LiveGame) -> dict[str, Any]:
    """One line of the list of live games."""
    return {
        "id": g.id,
        "study": g.study,
        "phase": g.phase,
        "t": g.t,
        "kinds": g.kinds,
        "robot": g.team.robot,
        "task": g.team.played_task,
        "paused": bool(g.absent),
    }


async def watch(g: LiveGame) -> dict[str, Any]:
    """A live game as the researcher sees it: positions, the leader-follower graph
    (started on the first call, in a thread: its first update compiles) and the robot's
    target. The engine updates the graph every tick from then on."""
    if g.graph is None:
        if g.watching is None:
            loop = asyncio.get_running_loop()
            model, goals, pos = g.team.model, g.goals, g.pos
            g.watching = loop.run_in_executor(None, _start_graph, model, goals, pos, g)
        g.graph = await g.watching
    target = getattr(g.rstate, "target", None)
    return {
        "id": g.id,
        "study": g.study,
        "phase": g.phase,
        "t": g.t,
        "max_steps": g.config.max_steps,
        "canvas": g.config.canvas,
        "capture_radius": g.config.capture_radius,
        "kinds": g.kinds,
        "pos": g.pos,
        "goals": g.goals,
        "alive": g.alive,
        "robot": g.team.robot,
        "task": g.team.played_task,
        "robot_target": int(np.asarray(target).reshape(-1)[0]) if target is not None else None,
        "graph": g.graph.snapshot(),
    }


def warm_live_graph(model: str, n_goals: int, n_agents: int) -> None:
    """Compile the live graph's update for games of this shape (the compile is shared)."""
    graph = LiveGraph(model, np.zeros((n_goals, 2), np.float32), n_agents)
    graph.update(np.zeros((n_agents, 2), np.float32), np.ones(n_goals, bool))


def _start_graph(model: str, goals: list, pos: list, g: LiveGame) -> LiveGraph:
    """A game's live graph, its update compiled (off the clock) on the current positions."""
    graph = LiveGraph(model, goals, len(pos))
    graph.update(pos, g.alive)
    return graph
