"""`lfg bench sim`: its body-radius rows and its option checks (tiny sizes)."""

from __future__ import annotations

import pytest

from lfg.bench import sim
from lfg.cli.main import main


def test_bench_lfg_plays_one_set_of_rows_per_body_radius():
    rows = sim.bench_lfg(batch_sizes=(4,), n_agents=3, n_goals=2, n_steps=5, repeats=1,
                         body_radii=(None, 0.0))  # fmt: skip
    assert [r["body_radius"] for r in rows] == [3.0, 0.0]  # None: the game's default, 3
    for r in rows:
        assert r["batch"] == 4 and r["agents"] == 3
        # 4 games, 5 steps, none ends (no step limit): 20 game-steps counted.
        assert r["agent_steps_per_s"] == pytest.approx(3 * r["game_steps_per_s"])
        assert r["game_steps_per_s"] > 0


def test_bench_sim_prints_the_body_radius(capsys):
    argv = ["bench", "sim", "--no-others", "--batch-sizes", "2", "--agents", "3", "--goals",
            "1", "--steps", "3", "--body-radius", "0"]  # fmt: skip
    assert main(argv) == 0
    assert "lfg (body 0)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("option", "value", "allowed"),
    [
        ("--body-radius", "-1", "numbers in [0, 50)"),
        ("--body-radius", "3,x", "numbers in [0, 50)"),
        ("--batch-sizes", "0", "integers >= 1"),
    ],
)
def test_bad_bench_sim_options_exit_2_naming_the_option(capsys, option, value, allowed):
    assert main(["bench", "sim", option, value]) == 2
    err = capsys.readouterr().err
    assert option in err and allowed in err
