"""networkx / JSON export, the round trip, the LeaderFollowerGraph container, the bench."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.graph import (
    LeaderFollowerGraph,
    bench_graph,
    edge_marginals,
    from_json,
    prune,
    to_json,
    to_networkx,
)

# Robot 0 (goes for g0), human 1 follows the robot, human 2 mostly follows human 1.
W = np.array(
    [
        [0.0, 0.0, 0.0, 1.0, 0.0],
        [0.7, 0.0, 0.1, 0.2, 0.0],
        [0.0, 0.6, 0.0, 0.1, 0.3],
    ]
)
KINDS = ("robot", "agent", "agent")


def test_to_networkx_nodes_and_edges() -> None:
    leader = prune(W)
    np.testing.assert_array_equal(leader, [3, 0, 1])
    g = to_networkx(W, leader, kinds=KINDS)
    assert g.graph == {"n_agents": 3, "n_goals": 2}
    assert [g.nodes[k]["kind"] for k in g] == ["robot", "agent", "agent", "goal", "goal"]
    assert g.nodes[4] == {"kind": "goal", "name": "goal 1", "index": 1}
    assert g.nodes[0]["name"] == "robot 0"
    assert sorted(g.edges) == [(0, 3), (1, 0), (1, 2), (1, 3), (2, 1), (2, 3), (2, 4)]
    assert g.edges[1, 0] == {"weight": 0.7, "selected": True}
    assert g.edges[1, 2] == {"weight": pytest.approx(0.1), "selected": False}
    assert sum(d["selected"] for *_, d in g.edges(data=True)) == 3
    plain = to_networkx(W)
    assert "selected" not in plain.edges[1, 0]
    assert {plain.nodes[k]["kind"] for k in range(3)} == {"agent"}


def test_json_round_trip() -> None:
    names = ("drone", "ann", "bob", "left island", "right island")
    d = to_json(W, prune(W), kinds=KINDS, names=names)
    back = from_json(json.loads(json.dumps(d)))
    np.testing.assert_array_equal(back.w, W)
    np.testing.assert_array_equal(back.leader, [3, 0, 1])
    assert back.kinds == KINDS + ("goal", "goal")
    assert back.names == names
    assert back.to_json() == d
    no_leader = from_json(to_json(W))
    assert no_leader.leader is None


def test_selected_zero_weight_edge_is_exported() -> None:
    cycle = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    leader = prune(cycle)
    g = to_networkx(cycle, leader)
    assert [e for e in g.edges if g.edges[e]["selected"]] == [(0, 1), (1, 2)]
    assert g.edges[1, 2]["weight"] == 0.0
    np.testing.assert_array_equal(from_json(to_json(cycle, leader)).leader, leader)


def test_export_errors() -> None:
    with pytest.raises(LfgError, match="kinds"):
        to_networkx(W, kinds=("robot", "human", "agent"))
    with pytest.raises(LfgError, match="unique"):
        to_networkx(W, names=("a", "a", "b", "c", "d"))
    with pytest.raises(LfgError, match="one"):
        to_json(np.stack([W, W]))
    with pytest.raises(LfgError, match="json"):
        from_json({"n_agents": 3})


def test_container() -> None:
    g = LeaderFollowerGraph.from_weights(W, marginals=True, kinds=KINDS)
    assert (g.n_agents, g.n_goals, g.robots) == (3, 2, (0,))
    np.testing.assert_array_equal(g.goals(), [0, 0, 0])
    np.testing.assert_array_equal(g.followers(), [2, 1, 0])
    assert g.most_influential() == 1  # the robot (2 followers) is excluded by default
    assert g.most_influential(exclude=()) == 0
    np.testing.assert_allclose(g.marginals, edge_marginals(W))
    assert g.to_networkx().number_of_nodes() == 5
    exact = LeaderFollowerGraph.from_weights(W, method="exact")
    np.testing.assert_array_equal(exact.leader, [3, 0, 1])
    with pytest.raises(LfgError, match="leader"):
        LeaderFollowerGraph(w=W, leader=np.array([1, 0, 3]))
    with pytest.raises(LfgError, match="no pruned leaders"):
        LeaderFollowerGraph(w=W).goals()


def test_bench_graph_smoke() -> None:
    out = bench_graph(batch=4, n_agents=3, n_goals=2, repeats=1)
    for key in ("greedy_graphs_per_s", "exact_graphs_per_s", "marginals_graphs_per_s"):
        assert out[key] > 0
    assert (out["batch"], out["n_agents"], out["n_goals"]) == (4, 3, 2)
    with pytest.raises(LfgError, match="repeats"):
        bench_graph(repeats=0)
    with pytest.raises(LfgError, match="n_goals"):
        bench_graph(n_goals=0)
