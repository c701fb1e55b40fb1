"""Narrowing games to the agent columns they use: same scores, every game once."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from lfg.data.compact import (
    PER_AGENT_META,
    column_invariant,
    is_column_invariant,
    narrow_agents,
    used_columns,
    width_groups,
)
from lfg.data.dataset import PER_GAME_META, UNKNOWN_LEADER, Dataset
from lfg.errors import LfgError
from lfg.graph.baselines import (
    directional_correlation_scores,
    heading_scores,
    nearest_scores,
    random_scores,
)
from lfg.graph.mflica import mflica_scores
from lfg.model.checkpoint import load_model

MODELS = Path(__file__).resolve().parents[2] / "lfg" / "models"


def padded_scene() -> Dataset:
    """4 games x 60 steps x 12 columns x 2 goals; each game uses a different, scattered
    set of columns (1, 3, 5 and 12 of them), people come and go, groups and ped_ids."""
    rng = np.random.default_rng(5)
    g, t, a, m = 4, 60, 12, 2
    pos = np.cumsum(rng.normal(0, 2, (g, t, a, 2)), axis=1).astype(np.float32) + 250
    present = np.zeros((g, t, a), bool)
    uses = [[7], [2, 5, 9], [0, 3, 4, 8, 11], list(range(a))]
    for k, cols in enumerate(uses):
        for c in cols:
            lo = rng.integers(0, 30)
            present[k, lo : lo + rng.integers(15, 50), c] = True
    leader = rng.integers(-1, a + m, (g, t, a)).astype(np.int16)
    return Dataset(
        agent_pos=pos,
        agent_present=present,
        goal_pos=rng.uniform(50, 450, (g, m, 2)).astype(np.float32),
        goal_alive=np.ones((g, t, m), bool),
        leader=leader,
        action=rng.integers(-1, 5, (g, t, a)).astype(np.int8),
        length=np.array([60, 50, 60, 45], np.int32),
        game_id=np.arange(10, 10 + g, dtype=np.int64),
        is_robot=np.zeros(a, bool),
        meta={
            "groups": [[], [[2, 9]], [[0, 3, 4], [8, 1]], [[1, 2], [5, 6, 7]]],
            "ped_ids": [[100 * k + c for c in range(a)] for k in range(g)],
            "step_seconds": 0.4,
        },
    )


def test_used_columns_and_parts_cover_every_game_once():
    ds = padded_scene()
    used = used_columns(ds)
    assert [u.tolist() for u in used] == [[7], [2, 5, 9], [0, 3, 4, 8, 11], list(range(12))]
    parts = width_groups(ds, part_entries=0)
    assert sorted(np.concatenate([g for g, _ in parts]).tolist()) == [0, 1, 2, 3]
    widths = {int(k): p.n_agents for games, p in parts for k in games}
    assert widths == {0: 1, 1: 3, 2: 5, 3: 12}
    # A part costs as much as scoring 60 x 5 x 7 entries: games 0 and 1 share width 3
    # (cost 2 x 60 x 3 x 5 + c below 60 x (1 x 3 + 3 x 5) + 2c).
    c = 60 * 5 * 7
    merged = {int(k): p.n_agents for games, p in width_groups(ds, c) for k in games}
    assert merged == {0: 3, 1: 3, 2: 5, 3: 12}
    for games, part in parts:
        part.validate()
        for row, k in enumerate(games):
            # The used columns come first: presence there equals the original's.
            n = len(used[k])
            np.testing.assert_array_equal(
                part.agent_present[row, :, :n], ds.agent_present[k][:, used[k]]
            )
            assert not part.agent_present[row, :, n:].any()


def test_narrowing_keeps_leaders_groups_and_ids():
    ds = padded_scene()
    cols = np.array([[7, 0, 1, 2], [2, 5, 9, 0], [0, 3, 4, 8], [11, 10, 9, 8]])
    nar = narrow_agents(ds, cols)
    nar.validate()
    assert nar.meta["ped_ids"][1] == [102, 105, 109, 100]
    # Group [8, 1] of game 2 loses 1 (not kept) and so drops; game 3 keeps none.
    assert nar.meta["groups"] == [[], [[0, 2]], [[0, 1, 2]], []]
    assert nar.meta["step_seconds"] == 0.4
    for k in range(ds.n_games):
        lead = ds.leader[k][:, cols[k]].astype(int)
        want = np.full(lead.shape, UNKNOWN_LEADER)
        for new, old in enumerate(cols[k]):
            want[lead == old] = new
        goal = lead >= ds.n_agents
        want[goal] = lead[goal] - ds.n_agents + cols.shape[1]
        np.testing.assert_array_equal(nar.leader[k], want)
        np.testing.assert_array_equal(nar.action[k], ds.action[k][:, cols[k]])
    assert PER_AGENT_META <= PER_GAME_META


@pytest.mark.parametrize(
    "scorer",
    [heading_scores, nearest_scores, mflica_scores, "model"],
    ids=["heading", "nearest", "mflica", "model"],
)
def test_scores_on_the_narrowed_games_are_the_full_scores(scorer):
    ds = padded_scene()
    if scorer == "model":
        scorer = load_model(MODELS / "sim3p.eqx").scores
    assert is_column_invariant(scorer)
    full = np.asarray(scorer(ds))
    for games, part in width_groups(ds, part_entries=0):
        got = np.asarray(scorer(part))
        w = part.n_agents
        for row, k in enumerate(games):
            used = used_columns(ds)[k]
            n = len(used)
            cand = np.concatenate([used, ds.n_agents + np.arange(ds.n_goals)])
            sub = full[k][:, used][:, :, cand]
            mine = got[row][:, :n][:, :, np.r_[:n, w : w + ds.n_goals]]
            np.testing.assert_allclose(mine, sub, atol=1e-6, rtol=1e-5)
            # Nothing leaks onto the columns a game never uses.
            assert not got[row][:, :n, n:w].any()


def test_which_scorers_are_marked():
    # Nagy's positive-delay criterion flips at ties that round differently on another
    # shape (zara01: group coherence 0.2896 whole, 0.2894 narrowed), so it is not marked.
    assert not is_column_invariant(directional_correlation_scores)
    assert not is_column_invariant(random_scores)
    assert not is_column_invariant(lambda d: d)
    assert is_column_invariant(column_invariant(lambda d: d))


def test_a_robot_or_a_full_width_dataset_is_one_part():
    ds = padded_scene()
    robot = dataclasses.replace(ds, is_robot=np.eye(12, dtype=bool)[0])
    assert [p is robot for _, p in width_groups(robot)] == [True]
    assert [p is ds for _, p in width_groups(ds, part_entries=10**12)] == [True]


def test_bad_columns_and_multiple_are_errors():
    ds = padded_scene()
    with pytest.raises(LfgError) as e:
        narrow_agents(ds, np.zeros((3, 2), int))
    assert e.value.field == "columns"
    with pytest.raises(LfgError, match="twice"):
        narrow_agents(ds, np.zeros((4, 2), int))
    with pytest.raises(LfgError, match="0..11"):
        narrow_agents(ds, np.full((4, 1), 12))
    with pytest.raises(LfgError) as e:
        width_groups(ds, part_entries=-1)
    assert e.value.field == "part_entries"
    robot = dataclasses.replace(ds, is_robot=np.eye(12, dtype=bool)[0])
    with pytest.raises(LfgError) as e:
        narrow_agents(robot, np.tile(np.arange(3), (4, 1)))
    assert e.value.field == "is_robot"


def test_evaluate_real_is_the_same_on_narrowed_games(monkeypatch):
    from lfg.experiments import eval_real
    from lfg.experiments.evaluate import evaluate_real

    ds = padded_scene()
    # random_scores draws per score shape: unmarked, it must see the whole games.
    scorers = {"model": heading_scores, "nearest": nearest_scores, "random": random_scores}
    calls, widths = [], {}
    real_groups, real_run = eval_real.width_groups, eval_real.run_scorer

    def spy(d):
        parts = real_groups(d, part_entries=0)
        calls.append([p.n_agents for _, p in parts])
        return parts

    def run(fn, name, sub):
        widths.setdefault(name, set()).add(sub.n_agents)
        return real_run(fn, name, sub)

    monkeypatch.setattr(eval_real, "width_groups", spy)
    monkeypatch.setattr(eval_real, "run_scorer", run)
    narrowed = evaluate_real(ds, scorers, horizons=(1, 5), stride=2)
    assert calls == [[1, 3, 5, 12]]
    assert widths == {"model": {1, 3, 5, 12}, "nearest": {1, 3, 5, 12}, "random": {12}}
    monkeypatch.setattr(eval_real, "width_groups", lambda d: [(np.arange(d.n_games), d)])
    whole = evaluate_real(ds, scorers, horizons=(1, 5), stride=2)
    # Equal but for the order of float sums over games (chance and lift, ~1e-16).
    assert flat(whole).keys() == flat(narrowed).keys()
    for k, v in flat(whole).items():
        assert flat(narrowed)[k] == (pytest.approx(v, rel=1e-12) if isinstance(v, float) else v)
    assert narrowed["group_coherence"]["n_examples"] > 0


def flat(x, key: str = "") -> dict:
    if isinstance(x, dict):
        return {k: v for name, y in x.items() for k, v in flat(y, f"{key}/{name}").items()}
    if isinstance(x, (list, tuple)):
        return {k: v for i, y in enumerate(x) for k, v in flat(y, f"{key}[{i}]").items()}
    return {key: x}
