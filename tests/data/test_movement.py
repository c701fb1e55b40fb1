"""Movement models behind one interface: the registry, the files they write, and the
goal-less label convention (own index: initiator) through the graph evaluation."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from lfg.cli.main import main
from lfg.data.movement import MOVEMENT_MODELS, MovementModel, movement_model
from lfg.data.movement.base import IntRange
from lfg.data.parquet import read_dataset
from lfg.errors import LfgError
from lfg.experiments.eval_graph import evaluate_graph_result

# The delayed-following tests' shape (6 agents, 120 steps, 3 games): one compile serves all.
SMALL = dict(n_agents=6, n_steps=120, present=IntRange(3, 6))


@pytest.mark.parametrize("name", sorted(set(MOVEMENT_MODELS) - {"assigned"}))
def test_every_model_is_a_movement_model_with_defaults(name):
    model = movement_model(name)
    assert isinstance(model, MovementModel) and model.name == name


def test_unknown_models_and_settings_name_the_field():
    with pytest.raises(LfgError, match="movement.*allowed: assigned, couzin"):
        movement_model("boids")
    with pytest.raises(LfgError) as e:
        movement_model("delayed_following", wings=2)
    assert e.value.field == "settings"


def test_the_assigned_game_keeps_its_goals():
    ds = movement_model("assigned", n_agents=2, n_goals=2, max_steps=30).simulate(
        jax.random.key(0), 4
    )
    assert ds.n_goals == 2 and ds.n_agents == 2 and (ds.leader[ds.valid] >= 0).all()


def _oracle(ds):
    """Scores that put all weight on the true leader; initiators get the zero row."""
    w = np.zeros((*ds.leader.shape, ds.n_agents), np.float32)
    lab = ds.leader.astype(np.int64)
    follower = (lab >= 0) & (lab != np.arange(ds.n_agents))
    g, t, i = np.nonzero(follower)
    w[g, t, i, lab[g, t, i]] = 1.0
    return w


def test_true_leaders_score_perfectly_and_nobody_leading_scores_no_initiator():
    ds = movement_model("delayed_following", **SMALL).simulate(jax.random.key(2), 3)
    res = evaluate_graph_result(ds, {"model": _oracle}, stride=5)
    fac = res.factions["model"]
    assert fac.root_accuracy == 1.0 and fac.initiator_f_score == 1.0
    assert res.accuracy == 1.0 and fac.n_examples == fac.n_root_examples > 0

    def uniform(d):
        w = np.ones((*d.leader.shape, d.n_agents), np.float32) * d.agent_present[:, :, None, :]
        w *= 1 - np.eye(d.n_agents, dtype=np.float32)
        return w / np.maximum(w.sum(-1, keepdims=True), 1)

    # Uniform rows lead to a chain: one initiator per game step, far fewer than labelled.
    fac = evaluate_graph_result(ds, {"model": uniform}, stride=5).factions["model"]
    assert fac.initiator_recall < 1.0


def test_simulate_writes_a_movement_dataset_that_reads_back(tmp_path, capsys):
    out = tmp_path / "flock.parquet"
    argv = ["simulate", "--movement", "delayed_following", "--players", "6", "--steps", "120"]
    assert main([*argv, "--games", "3", "--seed", "4", "--out", str(out)]) == 0
    assert "delayed_following games" in capsys.readouterr().out
    ds = read_dataset(out)
    want = movement_model("delayed_following", n_agents=6, n_steps=120).simulate(
        jax.random.key(4), 3
    )
    np.testing.assert_array_equal(ds.agent_pos, want.agent_pos)
    np.testing.assert_array_equal(ds.leader, want.leader)
    assert ds.n_goals == 0 and ds.meta["movement_model"] == "delayed_following"
    assert ds.select([2]).meta["game_params"] == [want.meta["game_params"][2]]


def test_evaluate_graph_names_a_bad_initiator_confidence(tmp_path, capsys):
    argv = ["evaluate", "graph", str(tmp_path / "x.parquet"), "--initiator-confidence", "2"]
    assert main(argv) == 2
    assert "initiator-confidence" in capsys.readouterr().err
