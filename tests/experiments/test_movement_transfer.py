"""Leave one movement model out: every fold trains without its held-out model, and the
results come out whole, through the CLI too."""

from __future__ import annotations

import json

import pytest

from lfg.cli.main import main
from lfg.errors import LfgError
from lfg.experiments.movement_transfer import MovementTransferSettings

TINY = [
    "--models",
    "delayed_following,social_force",
    "--held-out",
    "social_force",
    "--steps",
    "2",
    "--batch-size",
    "4",
    "--train-games",
    "6",
    "--fit-games",
    "2",
    "--test-games",
    "2",
    "--agents",
    "6",
    "--game-steps",
    "40",
]


def test_each_fold_holds_one_model_out_and_scores_every_method(tmp_path, capsys):
    out = tmp_path / "lomo"
    assert main(["evaluate", "transfer", "--out", str(out), *TINY]) == 0
    printed = capsys.readouterr().out
    assert "| social_force | model (threshold" in printed
    body = json.loads((out / "transfer.json").read_text())
    folds = {f["held_out"]: f for f in body["folds"]}
    assert set(folds) == {"social_force"}  # the one fold asked for
    for held, f in folds.items():
        assert held not in f["trained_on"] and f["trained_on"]
        assert (out / f"general-without-{held}.eqx").exists()
        assert set(f["scores"]) == {
            "model",
            "heading",
            "directional_correlation",
            "mflica",
            "nearest",
            "front",
            "mflica_factions",
        }
        assert f["threshold"] in body["settings"]["thresholds"]
        for sc in f["scores"].values():
            assert sc["n_examples"] > 0 and 0 <= sc["root_accuracy"] <= 1
    assert (out / "transfer.md").read_text().startswith("| held out |")


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        (dict(models=("couzin",)), "models"),
        (dict(models=("couzin", "boids")), "models"),
        (dict(steps=0), "steps"),
        (dict(thresholds=(1.0,)), "thresholds"),
        (dict(test_games=2, blocks=3), "blocks"),
        (dict(models=("couzin", "social_force"), held_out=("assigned",)), "held_out"),
    ],
)
def test_bad_settings_name_the_field(kw, field):
    with pytest.raises(LfgError) as e:
        MovementTransferSettings(**kw)
    assert e.value.field == field


def test_the_cli_names_a_bad_model_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "lomo"
    assert main(["evaluate", "transfer", "--out", str(out), "--models", "couzin,boids"]) == 2
    assert "models" in capsys.readouterr().err and not out.exists()
