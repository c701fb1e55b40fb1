"""Tests of the generic trajectory importer (`lfg import trajectories`) on handmade tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lfg.cli.main import main
from lfg.data.parquet import read_dataset, write_dataset
from lfg.data.trajectories import import_trajectories, locate, parse_columns
from lfg.errors import LfgError

FIELDS = ["agent_pos", "agent_present", "goal_pos", "goal_alive", "leader", "action", "length"]


def team_rows() -> list[tuple[int, int, float, float]]:
    """(agent, frame, x, y) at 10 frames per second, in metres, over frames 0..20 (2 s).

    agent 7: walks x 0 -> 2 m along y=0 (1 m/s), frames 0..20;
    agent 3: enters late and leaves early: frames 5..15, walks y 0 -> 1 m along x=1 (1 m/s);
    agent 5: stands at (2, 1), frames 0..20.
    """
    rows = [(7, f, 0.1 * f, 0.0) for f in range(21)]
    rows += [(3, f, 1.0, 0.1 * (f - 5)) for f in range(5, 16)]
    rows += [(5, f, 2.0, 1.0) for f in range(21)]
    # Interleave by frame, as trackers write them.
    return sorted(rows, key=lambda r: (r[1], r[0]))


def write_csv(path: Path, header: str = "agent,t,x,y", rows=None, sep: str = ",") -> Path:
    rows = team_rows() if rows is None else rows
    lines = [header.replace(",", sep)] + [sep.join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def moving_step_lengths(ds) -> np.ndarray:
    """Units moved per step by present agents that move (step length > 0)."""
    p = ds.agent_pos[0]
    pres = ds.agent_present[0]
    both = pres[1:] & pres[:-1]
    d = np.hypot(*(p[1:] - p[:-1])[both].T)
    return d[d > 1e-6]


def test_team_csv_presence_and_meta(tmp_path):
    ds = import_trajectories(write_csv(tmp_path / "team.csv"), fps=10, step_seconds=0.05)
    m = ds.meta
    assert ds.agent_pos.shape == (1, 41, 3, 2) and ds.length.tolist() == [41]
    assert ds.n_goals == 0 and ds.goal_pos.shape == (1, 0, 2) and ds.goal_alive.shape == (1, 41, 0)
    assert (ds.leader == -1).all() and (ds.action == -1).all() and not ds.is_robot.any()
    # Order of appearance, then id: 5 and 7 at step 0, then 3.
    assert m["agent_ids"] == [[5, 7, 3]]
    assert m["source"] == "trajectories" and m["t_unit"] == "frame" and m["fps"] == 10.0
    assert m["t0"] == 0.0 and m["dt"] == pytest.approx(0.5) and m["game_t0"] == [0.0]
    # Box 2 m x 1 m fitted into 450 units: 225 units per metre, centred.
    s, (ox, oy) = m["scale"], m["offset"]
    assert s == pytest.approx(225.0) and (ox, oy) == pytest.approx((25.0, 250 - 112.5))
    walker = ds.agent_pos[0, :, 1]
    np.testing.assert_allclose(
        (walker - [ox, oy]) / s, np.c_[np.arange(41) * 0.05, np.zeros(41)], atol=1e-4
    )
    # Agent 3 is present for frames 5..15 = steps 10..30 and held at its ends outside.
    pres = ds.agent_present[0, :, 2]
    assert not pres[:10].any() and pres[10:31].all() and not pres[31:].any()
    assert ds.agent_present[0, :, :2].all()
    np.testing.assert_allclose(ds.agent_pos[0, :10, 2], np.repeat(ds.agent_pos[0, 10:11, 2], 10, 0))
    np.testing.assert_allclose(ds.agent_pos[0, 31:, 2], np.repeat(ds.agent_pos[0, 30:31, 2], 10, 0))
    np.testing.assert_allclose((ds.agent_pos[0, 30, 2] - [ox, oy]) / s, [1.0, 1.0], atol=1e-4)
    # Input rows map back to (game, step, column).
    game, step, col = locate(ds, [3, 7, 5, 99], [5.0, 20.0, 1.0, 0.0])
    assert game.tolist() == [0, 0, 0, -1] and step.tolist() == [10, 40, 2, -1]
    assert col.tolist() == [2, 1, 0, -1]


def test_default_step_makes_median_speed_one_unit(tmp_path):
    ds = import_trajectories(write_csv(tmp_path / "team.csv"), fps=10)
    m = ds.meta
    assert m["median_speed"] == pytest.approx(1.0) and m["speed"] == pytest.approx(1.0)
    assert m["step_seconds"] == pytest.approx(1 / 225)
    assert np.median(moving_step_lengths(ds)) == pytest.approx(1.0, abs=1e-3)
    # --speed: the given speed becomes 1 unit per step instead (here 2 units per step).
    fast = import_trajectories(tmp_path / "team.csv", fps=10, speed=0.5)
    assert np.median(moving_step_lengths(fast)) == pytest.approx(2.0, abs=1e-3)


def test_fps_frames_equal_seconds(tmp_path):
    frames = import_trajectories(write_csv(tmp_path / "f.csv"), fps=10)
    secs_rows = [(a, f / 10, x, y) for a, f, x, y in team_rows()]
    secs = import_trajectories(write_csv(tmp_path / "s.csv", rows=secs_rows))
    np.testing.assert_allclose(frames.agent_pos, secs.agent_pos, atol=1e-4)
    np.testing.assert_array_equal(frames.agent_present, secs.agent_present)
    assert frames.meta["dt"] == pytest.approx(10 * secs.meta["dt"])
    assert secs.meta["t_unit"] == "s" and secs.meta["fps"] is None


def test_round_trip_zero_goals_and_exits(tmp_path):
    src = write_csv(tmp_path / "team.csv")
    for goals, m in (("none", 0), ("exits", 2)):
        ds = import_trajectories(src, fps=10, step_seconds=0.05, goals=goals)
        assert ds.n_goals == m and ds.goal_alive.all()
        back = read_dataset(write_dataset(ds, tmp_path / f"{goals}.parquet"))
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(ds, f), getattr(back, f), err_msg=f)
        assert back.meta["agent_ids"] == [[5, 7, 3]] and back.meta["goal_source"] == goals
    # Exits: agent 7 leaves on the right (x = 2 m), agent 3 at the top; agent 5 stands in
    # the top-right corner (nearest side: right).
    ds = import_trajectories(src, fps=10, goals="exits")
    s, off = ds.meta["scale"], np.array(ds.meta["offset"])
    np.testing.assert_allclose(
        ds.goal_pos[0], s * np.array([[2.0, 0.5], [1.0, 1.0]]) + off, atol=1e-3
    )


def test_goals_file_renamed_columns_and_semicolons(tmp_path):
    src = write_csv(
        tmp_path / "team.csv",
        header="id,frame,pos_x,pos_y,extra",
        sep=";",
        rows=[(*r, "z") for r in team_rows()],
    )
    (tmp_path / "goals.csv").write_text("goal,x,y\ndoor,0,1\nwindow,2,0\n")
    out = tmp_path / "out.parquet"
    rc = main(
        [
            "import",
            "trajectories",
            str(src),
            "--out",
            str(out),
            "--fps",
            "10",
            "--columns",
            "agent=id,t=frame,x=pos_x,y=pos_y",
            "--goals",
            str(tmp_path / "goals.csv"),
        ]
    )
    assert rc == 0
    ds = read_dataset(out)
    s, off = ds.meta["scale"], np.array(ds.meta["offset"])
    assert ds.meta["goal_ids"] == ["door", "window"] and ds.meta["goal_source"] == "file"
    assert ds.meta["columns"] == {"agent": "id", "t": "frame", "x": "pos_x", "y": "pos_y"}
    np.testing.assert_allclose(
        ds.goal_pos[0], s * np.array([[0.0, 1.0], [2.0, 0.0]]) + off, atol=1e-3
    )
    assert parse_columns("t=frame, x = px") == {"t_col": "frame", "x_col": "px"}
    with pytest.raises(LfgError, match="columns"):
        parse_columns("who=id")


def test_window_cutting_and_max_agents(tmp_path):
    src = write_csv(tmp_path / "team.csv")
    ds = import_trajectories(src, fps=10, step_seconds=0.05, window=0.5)
    assert ds.n_games == 5 and ds.length.tolist() == [10, 10, 10, 10, 1]
    assert ds.meta["window_steps"] == 10 and ds.meta["game_t0"] == pytest.approx([0, 5, 10, 15, 20])
    assert ds.meta["agent_ids"][0] == [5, 7, None]  # agent 3 enters at frame 5
    assert not ds.agent_present[0, :, 2].any()
    assert ds.meta["agent_ids"][1] == [3, 5, 7] and ds.meta["agent_ids"][3] == [3, 5, 7]
    # Frame 12 is step 4 of game 2; agent 3 is column 0 there.
    assert [v.tolist() for v in locate(ds, [3], [12])] == [[2], [4], [0]]
    one = import_trajectories(src, fps=10, step_seconds=0.05, max_agents=2)
    assert one.meta["agent_ids"] == [[5, 7]]  # agent 3 is present for the fewest steps


def test_gaps_scale_and_no_fit(tmp_path):
    # Agent 1 misses frames 3..4 (bridged) and 10..19 (a hole: absent).
    frames = [0, 1, 2, 5, 6, 7, 8, 9, 20, 21]
    rows = [(1, f, float(f), 0.0) for f in frames] + [(2, f, 0.0, 1.0) for f in range(22)]
    src = write_csv(tmp_path / "gaps.csv", rows=rows)
    ds = import_trajectories(src, fps=1, step_seconds=1.0, fit=False)
    assert ds.meta["scale"] == 1.0 and ds.meta["offset"] == [0.0, 0.0]
    pres = ds.agent_present[0, :, ds.meta["agent_ids"][0].index(1)]
    assert pres[:10].all() and not pres[10:20].any() and pres[20:].all()
    np.testing.assert_allclose(ds.agent_pos[0, 3, 0], [3.0, 0.0])  # interpolated
    np.testing.assert_allclose(ds.agent_pos[0, 12, 0], [9.0, 0.0])  # nearest present step
    wide = import_trajectories(src, fps=1, step_seconds=1.0, max_gap=20)
    assert wide.agent_present.all()
    scaled = import_trajectories(src, fps=1, step_seconds=1.0, scale=2.0)
    assert scaled.meta["scale"] == 2.0
    lo, hi = scaled.agent_pos[0].reshape(-1, 2).min(0), scaled.agent_pos[0].reshape(-1, 2).max(0)
    np.testing.assert_allclose((lo + hi) / 2, [250, 250], atol=1e-4)  # centred, 42 x 2 units


def test_parquet_input_with_string_ids(tmp_path):
    rows = team_rows()
    table = pa.table(
        {
            "agent": [f"ant-{a}" for a, *_ in rows],
            "t": pa.array([f for _, f, *_ in rows], pa.int32()),
            "x": [x for *_, x, _ in rows],
            "y": [y for *_, y in rows],
        }
    )
    pq.write_table(table, tmp_path / "ants.parquet")
    ds = import_trajectories(tmp_path / "ants.parquet", fps=10, step_seconds=0.05)
    assert ds.meta["agent_ids"] == [["ant-5", "ant-7", "ant-3"]]
    ref = import_trajectories(write_csv(tmp_path / "team.csv"), fps=10, step_seconds=0.05)
    np.testing.assert_allclose(ds.agent_pos, ref.agent_pos)
    bad = table.set_column(2, "x", pa.array([None] + [1.0] * (len(rows) - 1), pa.float64()))
    pq.write_table(bad, tmp_path / "bad.parquet")
    with pytest.raises(LfgError, match="row 1: empty value") as e:
        import_trajectories(tmp_path / "bad.parquet")
    assert e.value.field == "x"


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda ls: ls.__setitem__(6, "7,2,abc,0"), "x: line 7: could not parse 'abc' as a number"),
        (
            lambda ls: ls.__setitem__(0, "id,frame,x,y"),
            "agent: missing column; team.csv has columns id, frame, x, y",
        ),
        (lambda ls: ls.__setitem__(6, "7,1,0.5,0"), "t: line 7: agent 7 at t 1 already on line 5"),
        (
            lambda ls: ls.append("7,3,9,9"),
            "t: line 55: agent 7 goes back in time (t 3 after 20 on line 54)",
        ),
        (lambda ls: ls.__setitem__(6, "7,2,0,inf"), "y: line 7: 'inf' is not a finite number"),
        (lambda ls: ls.__setitem__(6, "7,2,0"), "team.csv line 7: expected 4 fields"),
        (lambda ls: ls.__delitem__(slice(1, None)), "no rows after the header"),
    ],
)
def test_bad_file_exit_2_and_no_output(tmp_path, capsys, edit, message):
    lines = write_csv(tmp_path / "team.csv").read_text().splitlines()
    edit(lines)
    (tmp_path / "team.csv").write_text("\n".join(lines) + "\n")
    out = tmp_path / "out" / "x.parquet"
    rc = main(
        ["import", "trajectories", str(tmp_path / "team.csv"), "--out", str(out), "--fps", "10"]
    )
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("lfg import: error: ") and message in err
    assert not out.exists() and not list(tmp_path.rglob("*.parquet*"))


def test_bad_settings_and_files_exit_2(tmp_path, capsys):
    src = write_csv(tmp_path / "team.csv")
    out = tmp_path / "x.parquet"
    for args, message in [
        (["--goals", str(tmp_path / "nope.csv")], "goals: "),
        (["--fps", "0"], "fps: must be a positive number"),
        (["--columns", "agent"], "columns: bad item 'agent'"),
        (["--max-agents", "0"], "max_agents: must be >= 1"),
    ]:
        assert main(["import", "trajectories", str(src), "--out", str(out), *args]) == 2
        assert message in capsys.readouterr().err and not out.exists()
    assert main(["import", "trajectories", str(tmp_path / "none.csv"), "--out", str(out)]) == 2
    assert "trajectories: " in capsys.readouterr().err
    # Nobody moves: the step cannot follow the speed unless given.
    still = write_csv(tmp_path / "still.csv", rows=[(1, f, 0.0, 0.0) for f in range(5)])
    assert main(["import", "trajectories", str(still), "--out", str(out)]) == 2
    assert "speed: no agent moves" in capsys.readouterr().err
    assert (
        main(["import", "trajectories", str(still), "--out", str(out), "--step-seconds", "1"]) == 0
    )
    assert read_dataset(out).n_agents == 1


def test_a_fit_that_squeezes_neighbours_into_contact_warns(tmp_path):
    # Two agents walking side by side 2 input units apart along a 2,900-unit track: the
    # box fit scales by ~0.16, which puts them 0.3 units apart (contact is 6).
    rows = [(a, f, 29.0 * f, 2.0 * a) for f in range(101) for a in (0, 1)]
    src = write_csv(tmp_path / "long.csv", rows=rows)
    with pytest.warns(UserWarning, match="contact distance of 6 units.*--scale 25 puts"):
        ds = import_trajectories(src, fps=1)
    assert ds.meta["median_spacing"] == pytest.approx(2.0 * ds.meta["scale"], rel=1e-3)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kept = import_trajectories(src, fps=1, scale=5.0)
    assert kept.meta["median_spacing"] == pytest.approx(10.0, rel=1e-3)


def test_a_file_with_one_agent_warns_that_nobody_can_follow(tmp_path):
    src = write_csv(tmp_path / "one.csv", rows=[(1, f, float(f), 0.0) for f in range(5)])
    with pytest.warns(UserWarning, match=r"no two agents .*\(1 agent\(s\) in the file\)"):
        ds = import_trajectories(src, fps=1)
    assert ds.meta["median_spacing"] is None and ds.n_agents == 1


def test_the_cli_prints_an_import_warning_as_one_line(tmp_path, capsys):
    src = write_csv(tmp_path / "one.csv", rows=[(1, f, float(f), 0.0) for f in range(5)])
    assert (
        main(
            ["import", "trajectories", str(src), "--fps", "1", "--out", str(tmp_path / "o.parquet")]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "lfg import: warning: no two agents are ever present at once" in err
