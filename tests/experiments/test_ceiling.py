"""The influence ceiling: hindsight best and worst over a library of robots."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.experiments.ceiling import (
    format_ceiling,
    influence_ceiling,
    plot_ceiling,
    robot_library,
)
from lfg.experiments.tasks import CellSpec, run_cell
from lfg.planning.wander import WanderRobot


def test_the_library_holds_the_model_free_rows_lead_variants_and_wanderers():
    lib = robot_library("adversarial", wanderers=2)
    for name in ("random", "stay", "to_one_pursuer", "to_farthest_goal", "lead_from_ahead"):
        assert name in lib
    assert not any(n.startswith("LFG") for n in lib)
    assert "wander" not in lib and lib["wander[seed=1]"] == WanderRobot(seed=1)
    leads = [n for n in lib if n.startswith("lead_from_ahead[")]
    assert len(leads) == 8  # 3 turns x 3 distances, less the default
    coop = robot_library("cooperative", wanderers=0, lead_variants=False)
    assert "to_target_goal" in coop and "to_one_pursuer" not in coop
    assert not any(n.startswith(("wander", "lead_from_ahead[")) for n in coop)
    with pytest.raises(LfgError) as e:
        robot_library("adversarial", wanderers=-1)
    assert e.value.field == "wanderers"
    with pytest.raises(LfgError) as e:
        robot_library("adversarial", wanderers=0, rows=("stay",))
    assert e.value.field == "rows"


@pytest.mark.parametrize("kind", ["adversarial", "cooperative"])
def test_the_hindsight_bounds_hold_every_robot_and_match_its_own_games(kind, tmp_path):
    cell = CellSpec(kind, 3, 2, 6, 21, 120)
    lib = {
        "stay": robot_library(kind, 0, False)["stay"],
        "wander[seed=0]": WanderRobot(seed=0, every=10),
        "wander[seed=1]": WanderRobot(seed=1, every=10),
    }
    res = influence_ceiling(cell, lib)
    key = "rate" if kind == "cooperative" else "mean"
    means = [s[key] for s in res["rows"].values()]
    assert res["hindsight_worst"][key] <= min(means) <= max(means) <= res["hindsight_best"][key]
    assert res["rows"][res["best_row"]][key] == max(means)
    assert 0.0 <= res["changed"] <= 1.0
    # Each row is the robot's own games: playing it alone gives the same numbers.
    alone = run_cell(cell, {"stay": lib["stay"]})["stay"]
    metric = np.asarray(alone.success if kind == "cooperative" else alone.game_time, float)
    assert res["rows"]["stay"][key] == pytest.approx(metric.mean())
    if kind == "cooperative":
        assert 0.0 <= res["no_robot_wins"] + res["every_robot_wins"] <= 1.0
        assert res["changed"] == pytest.approx(1 - res["no_robot_wins"] - res["every_robot_wins"])
    text = format_ceiling(res)
    assert "hindsight best" in text and "stay" in text
    plot_ceiling([res, res], tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 0
    json.dumps(res)  # plain data
    with pytest.raises(LfgError) as e:
        influence_ceiling(cell, {"stay": lib["stay"]})
    assert e.value.field == "library"


def test_cli_plays_a_small_ceiling_and_names_bad_input(tmp_path, capsys):
    from lfg.cli.main import main

    for argv, field in (
        (["--cells", "coop:4:3"], "cells"),
        (["--games", "0"], "games"),
        (["--wanderers", "-2", "--games", "2"], "wanderers"),
        (["--rows", "LFG_nobody", "--games", "2"], "policy"),
        (["--humans", "nosuch", "--games", "2"], "humans"),
    ):
        assert main(["evaluate", "ceiling", *argv]) == 2, argv
        assert field in capsys.readouterr().err, argv
    out = tmp_path / "c.json"
    argv = [
        "evaluate",
        "ceiling",
        "--cells",
        "cooperative:3:2",
        "--games",
        "2",
        "--no-lead-variants",
    ]
    assert main([*argv, "--wanderers", "1", "--out", str(out), "--json"]) == 0
    (res,) = json.loads(out.read_text())
    assert res["kind"] == "cooperative" and "wander[seed=0]" in res["rows"]
    assert not any(k.startswith("lead_from_ahead[") for k in res["rows"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == [res]
