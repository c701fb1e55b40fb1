"""Faction metrics: true roots, root accuracy and initiator precision / recall / F."""

from __future__ import annotations

import numpy as np
import pytest

from lfg.graph.factions import (
    FactionAccuracy,
    faction_accuracy,
    faction_counts,
    initiators,
    true_roots,
)

A = 4  # agents 0-3, goals 4-5


def test_true_roots_follow_chains_and_unknown_labels():
    # 1 -> 0 -> goal 4; 2 -> goal 5; 3 -> 2.  Second graph: 0 -> 1 -> unknown (-1).
    label = np.array([[4, 0, 5, 2], [1, -1, 4, 0]])
    root, known = true_roots(label, A)
    assert root[0].tolist() == [0, 0, 2, 2]
    assert known[0].all()
    assert root[1].tolist() == [1, 1, 2, 1]
    assert known[1].tolist() == [False, False, True, False]
    assert initiators(label, A).tolist() == [
        [True, False, True, False],
        [False, False, True, False],
    ]


def test_counts_and_rates_by_hand():
    label = np.array([[4, 0, 5, 2], [1, -1, 4, 0]])
    evaluated = np.array([[True, True, True, True], [True, False, True, True]])
    # Predicted graph 0: 1 -> 0 -> goal, 2 -> goal, 3 -> 1 (root 0, wrong).
    # Graph 1: every agent follows a goal (roots themselves).
    pred_leader = np.array([[4, 0, 4, 1], [4, 5, 4, 5]])
    pred_root = np.array([[0, 0, 2, 0], [0, 1, 2, 3]])
    c = faction_counts(pred_root, initiators(pred_leader, A), label, evaluated, A)
    # examples 7; known roots: 4 in graph 0 + agent 2 in graph 1 = 5; hits 3 + 1.
    # true initiators among examples: (0,0), (0,2), (1,2); predicted: (0,0), (0,2),
    # (1,0), (1,2), (1,3).
    assert c.tolist() == [7, 5, 4, 3, 2, 0]
    fa = faction_accuracy(c)
    assert isinstance(fa, FactionAccuracy)
    assert fa.root_accuracy == pytest.approx(4 / 5)
    assert fa.initiator_precision == pytest.approx(3 / 5)
    assert fa.initiator_recall == 1.0
    assert fa.initiator_f_score == pytest.approx(2 * 0.6 / 1.6)
    assert fa.to_dict()["true_positives"] == 3


def test_rates_undefined_without_examples():
    fa = faction_accuracy(np.zeros(6))
    assert fa.root_accuracy is None and fa.initiator_f_score is None
    # Initiators exist but none predicted: precision undefined, recall 0, F undefined.
    fa = faction_accuracy([3, 3, 1, 0, 0, 2])
    assert fa.initiator_precision is None and fa.initiator_recall == 0.0
    assert fa.initiator_f_score is None
    # Counts add over batches.
    a = faction_counts([[0, 0]], [[True, False]], [[2, 0]], [[True, True]], 2)
    b = faction_counts([[1, 1]], [[True, True]], [[1, 2]], [[True, True]], 2)
    assert (a + b).tolist() == [4, 4, 4, 2, 1, 0]


def test_true_roots_of_bad_labels():
    # Agents 2, 3 label each other (a cycle); agent 0 follows unknown.
    root, known = true_roots(np.array([[-1, 0, 3, 2]]), A)
    assert known.tolist() == [[False, False, False, False]]
    assert root[0, 2:].tolist() == [-1, -1]


def test_a_label_naming_the_agent_itself_marks_an_initiator():
    # Goal-less data: 0 leads itself, 1 -> 0, 2 leads itself, 3 -> 2 -> itself.
    label = np.array([[0, 0, 2, 2]])
    root, known = true_roots(label, A)
    assert root.tolist() == [[0, 0, 2, 2]] and known.all()
    assert initiators(label, A).tolist() == [[True, False, True, False]]
