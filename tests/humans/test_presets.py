"""Human-model presets and JSON files (`--humans NAME|FILE.json`)."""

import json

import pytest

from lfg.cli.main import main
from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.humans.presets import PRESETS, from_dict, load_humans
from lfg.humans.targets import NearestTarget, SocialTarget


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_round_trips_through_json(name, tmp_path):
    p = load_humans(name)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(p.to_dict()))
    q = load_humans(path)
    assert q.humans == p.humans and q.body_radius == p.body_radius and q.make_way == p.make_way


def test_presets_are_what_their_names_say():
    v1, lit, new = load_humans("v1"), load_humans("paper-literal"), load_humans("default")
    assert v1.body_radius == 0 and v1.humans.follow_rule.approach_cos is None
    assert v1.humans.follow_goal_share == 0 and v1.humans.target_rule.weight == 60
    assert lit.humans.field.quad_radius is None and not lit.humans.follow_rule.enabled
    assert isinstance(lit.humans.target_rule, NearestTarget) and lit.body_radius == 0
    assert new.body_radius is None and new.game(GameConfig()).body_radius == 3.0
    assert new.humans.follow_rule.approach_cos == 0.0
    assert v1.game(GameConfig()).body_radius == 0.0
    assert new.assigned().make_way > 0 and v1.assigned().make_way == 0


def test_a_file_overrides_fields_of_its_base():
    p = from_dict(
        {
            "base": "v1",
            "theta_goal": 0.7,
            "noise": {"kind": "boltzmann", "level": 0.3},
            "target_rule": {"weight": 10},
            "body_radius": 2,
        }
    )
    assert p.humans.theta_goal == 0.7 and p.humans.noise.kind == "boltzmann"
    assert isinstance(p.humans.target_rule, SocialTarget) and p.humans.target_rule.weight == 10
    assert p.humans.target_rule.range == 80.0  # kept from v1
    assert p.body_radius == 2.0 and p.humans.follow_goal_share == 0.0
    q = from_dict({"target_rule": {"kind": "nearest", "hysteresis": 3}})
    assert q.humans.target_rule == NearestTarget(hysteresis=3.0)


@pytest.mark.parametrize(
    ("d", "field", "allowed"),
    [
        ({"theta_gaol": 1}, "humans.theta_gaol", "theta_goal"),
        ({"noise": {"kind": "x"}}, "humans.noise.kind", "boltzmann"),
        ({"noise": {"level": "a"}}, "humans.noise.level", "number"),
        ({"target_rule": {"kind": "social", "weight": "x"}}, "humans.target_rule.weight", "number"),
        ({"target_rule": {"kind": "bogus"}}, "humans.target_rule.kind", "social"),
        ({"follow_rule": {"range": -1}}, "humans.follow_rule.range", ">= 0"),
        ({"follow_rule": {"patience": 1.5}}, "humans.follow_rule.patience", "integer"),
        ({"field": {"repulsion": "z"}}, "humans.field.repulsion", "squared"),
        ({"body_radius": "a"}, "humans.body_radius", "number"),
        ({"heading_decay": 2.0}, "humans.heading_decay", "(0, 1]"),
        ({"base": "v9"}, "humans.base", "paper-literal"),
        ({"crowd_includes_robot": 1}, "humans.crowd_includes_robot", "true or false"),
    ],
)
def test_bad_fields_name_the_field_and_what_is_allowed(d, field, allowed):
    with pytest.raises(LfgError) as e:
        from_dict(d)
    assert e.value.field == field and allowed in str(e.value)


def test_bad_specs_are_clear(tmp_path):
    with pytest.raises(LfgError, match="preset"):
        load_humans("nope")
    with pytest.raises(LfgError, match="not found"):
        load_humans(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(LfgError, match="cannot read"):
        load_humans(bad)


def test_cli_commands_take_humans_and_exit_2_on_a_bad_file(tmp_path, capsys):
    bad = tmp_path / "h.json"
    bad.write_text(json.dumps({"follow_rule": {"rnage": 3}}))
    for argv in (
        [
            "simulate",
            "--players",
            "2",
            "--goals",
            "1",
            "--games",
            "1",
            "--out",
            str(tmp_path / "x.parquet"),
            "--humans",
            str(bad),
        ],
        ["reproduce", "--quick", "--out", str(tmp_path / "r"), "--humans", str(bad)],
        ["evaluate", "graph", "--games", "2", "--humans", str(bad)],
        ["serve", "--humans", str(bad), "--port", "1"],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "humans.follow_rule.rnage" in err and "allowed" in err, argv
    assert not (tmp_path / "x.parquet").exists() and not (tmp_path / "r").exists()
    out = tmp_path / "v1.parquet"
    assert (
        main(
            [
                "simulate",
                "--players",
                "2",
                "--goals",
                "1",
                "--games",
                "2",
                "--max-steps",
                "30",
                "--out",
                str(out),
                "--humans",
                "v1",
            ]
        )
        == 0
    )
    from lfg.data.parquet import read_dataset

    assert read_dataset(out).meta["config"]["body_radius"] == 0.0
