import numpy as np
import pytest

from lfg.cli.main import main
from lfg.data.parquet import read_dataset


def test_simulate_then_render(tmp_path, capsys):
    out = tmp_path / "d.parquet"
    assert (
        main(
            [
                "simulate",
                "--players",
                "2",
                "--goals",
                "2",
                "--games",
                "8",
                "--seed",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    ds = read_dataset(out)
    assert ds.n_games == 8 and ds.n_agents == 2 and ds.n_goals == 2
    assert main(["render", str(out), "--game", "1", "--out", str(tmp_path / "g.png")]) == 0
    assert (tmp_path / "g.png").stat().st_size > 0
    assert "wrote" in capsys.readouterr().out
    # --view canvas draws the whole plane: a square; the default zooms to the agents.
    from PIL import Image

    whole = tmp_path / "whole.png"
    assert main(["render", str(out), "--game", "1", "--view", "canvas", "--out", str(whole)]) == 0
    w, h = Image.open(whole).size
    assert w == h and Image.open(tmp_path / "g.png").size != (w, h)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["simulate", "--players", "0", "--goals", "2", "--games", "3"], "players"),
        (["simulate", "--players", "2", "--goals", "0", "--games", "3"], "goals"),
        (["simulate", "--players", "2", "--goals", "1", "--games", "0"], "games"),
        (
            ["simulate", "--players", "2", "--goals", "1", "--games", "2", "--noise", "loud"],
            "noise",
        ),
        (["simulate", "--goals", "1", "--games", "2"], "players"),
        (["simulate", "--movement", "boids", "--games", "2"], "movement"),
        (["simulate", "--movement", "couzin", "--goals", "2", "--games", "2"], "goals"),
        (
            ["simulate", "--movement", "delayed_following", "--players", "0", "--games", "2"],
            "n_agents",
        ),
    ],
)
def test_bad_simulate_input_exits_2_and_writes_nothing(tmp_path, capsys, argv, needle):
    out = tmp_path / "x.parquet"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "error" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_wrong_output_suffix_and_foreign_input(tmp_path, capsys):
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
                "--out",
                str(tmp_path / "x.csv"),
            ]
        )
        == 2
    )
    assert ".parquet" in capsys.readouterr().err
    (tmp_path / "f.parquet").write_text("not parquet")
    assert main(["render", str(tmp_path / "f.parquet"), "--out", str(tmp_path / "a.gif")]) == 2
    assert "data" in capsys.readouterr().err
    assert not (tmp_path / "a.gif").exists()


def test_render_bad_game_index_and_extension(tmp_path, capsys):
    out = tmp_path / "d.parquet"
    main(["simulate", "--players", "1", "--goals", "1", "--games", "2", "--out", str(out)])
    assert main(["render", str(out), "--game", "5", "--out", str(tmp_path / "a.gif")]) == 2
    assert "game" in capsys.readouterr().err
    assert main(["render", str(out), "--out", str(tmp_path / "a.mp4")]) == 2
    assert ".gif" in capsys.readouterr().err


def test_argparse_errors_exit_2_with_one_line(capsys):
    assert main(["simulate", "--players", "two"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--players" in err and "'two'" in err
    with pytest.raises(SystemExit) as e:  # --help still exits 0
        main(["simulate", "--help"])
    assert e.value.code == 0


def test_demo_writes_its_outputs(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--games", "6", "--players", "2"]) == 0
    for name in ("games.parquet", "game0.gif", "game0.png", "games.png"):
        assert (tmp_path / name).exists()
    assert str(tmp_path) in capsys.readouterr().out
    assert np.isfinite(read_dataset(tmp_path / "games.parquet").agent_pos).all()
