"""Two reproductions compared cell by cell (`lfg evaluate runs`)."""

import json

import pytest

from lfg.cli.main import main
from lfg.errors import LfgError
from lfg.experiments.compare_runs import compare_tables, format_changes


def _results(adv_mean: float, coop_rate: float) -> dict:
    return {
        "tables": {
            "cells": {
                "adversarial:4:2": {
                    "summary": {
                        "random": {"n": 50, "mean": adv_mean, "ci95_low": 250.0, "ci95_high": 270.0}
                    }
                },
                "cooperative:4:2": {
                    "summary": {
                        "to_target_goal": {
                            "n": 100,
                            "rate": coop_rate,
                            "ci95_low": 0.3,
                            "ci95_high": 0.5,
                        },  # fmt: skip
                        "only_old": {"n": 100, "rate": 0.1, "ci95_low": 0.0, "ci95_high": 0.2},
                    }
                },
            }
        }
    }


def test_each_cell_both_runs_have_is_checked_against_the_old_interval():
    old, new = _results(260.0, 0.4), _results(271.0, 0.45)
    del new["tables"]["cells"]["cooperative:4:2"]["summary"]["only_old"]
    changes = compare_tables(old, new)
    assert [(c.cell, c.policy, c.inside) for c in changes] == [
        ("adversarial:4:2", "random", False),
        ("cooperative:4:2", "to_target_goal", True),
    ]
    text = format_changes(changes)
    assert "**no**" in text and "1 of 2 new means inside" in text


def test_a_run_without_tables_is_refused():
    with pytest.raises(LfgError, match="new.*Tables II-IV"):
        compare_tables(_results(1.0, 0.1), {"claims": {}})


def test_the_cli_compares_two_folders_and_refuses_a_missing_one(tmp_path, capsys):
    for name, mean in (("a", 260.0), ("b", 255.0)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps(_results(mean, 0.4)))
    assert main(["evaluate", "runs", str(tmp_path / "a"), str(tmp_path / "b"), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["policy"]: r["inside"] for r in rows} == {
        "random": True, "to_target_goal": True, "only_old": True
    }  # fmt: skip
    assert main(["evaluate", "runs", str(tmp_path / "a"), str(tmp_path / "nothing")]) == 2
    assert "results" in capsys.readouterr().err
