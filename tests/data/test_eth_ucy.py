"""Tests of the ETH/UCY importer on a handmade scene and a slice of the real zara01 scene."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lfg.data.eth_ucy import import_eth_ucy
from lfg.errors import LfgError

REAL = Path("/work/shared/data/eth-ucy")


def obs_row(frame: int, ped: int, x: float, y: float) -> str:
    # Real files mix widths and use CRLF in some scenes: mimic both.
    return f"  {frame:.7e}   {ped:.7e}  {x:.7e}   0.0000000e+00  {y:.7e}  0 0 0   \r\n"


def write_scene(d: Path, destinations: str = "0 2\n100 2\n", groups: str = "1 2\n\n 3 \n2 3 99\n"):
    """A scene of 3 people, frames 10 apart (0.4 s), box x 0..8 m, y 0..4.16 m.

    ped 1: walks x 0 -> 8 m along y=0 over frames 0..80 (2.5 m/s);
    ped 2: walks y 0 -> 4.16 m along x=4 over frames 40..120 (1.3 m/s);
    ped 3: stands at (8, 4) for frames 0..120.
    """
    d.mkdir(parents=True, exist_ok=True)
    rows = [obs_row(10 * k, 1, float(k), 0.0) for k in range(9)]
    rows += [obs_row(40 + 10 * k, 2, 4.0, 0.52 * k) for k in range(9)]
    rows += [obs_row(10 * k, 3, 8.0, 4.0) for k in range(13)]
    (d / "obsmat.txt").write_text("".join(rows), newline="")
    (d / "groups.txt").write_text(groups)
    (d / "destinations.txt").write_text(destinations)
    return d


def test_tiny_scene_mapping_presence_groups(tmp_path):
    ds = import_eth_ucy(write_scene(tmp_path / "tiny"), step_seconds=0.1)
    m = ds.meta
    assert ds.agent_pos.shape == (1, 49, 3, 2) and ds.length.tolist() == [49]
    assert m["source"] == "eth-ucy" and m["scene"] == "tiny" and m["frame_step"] == 10
    assert (ds.leader == -1).all() and ds.goal_alive.all() and not ds.is_robot.any()
    # One scale for both axes: 8 m wide -> 450 units; 4.16 m tall -> 234 units, centred.
    assert m["scale"] == pytest.approx(450 / 8)
    assert m["ped_ids"] == [[1, 3, 2]]  # in order of appearance, then ped_id
    s, (ox, oy) = m["scale"], m["offset"]
    p1 = ds.agent_pos[0, :, 0]
    np.testing.assert_allclose(p1[0], [25.0, 250 - 450 / 8 * 4.16 / 2], atol=1e-3)
    # Annotation k of ped 1 is at 0.4 k s = step 4 k; inverting the map gives metres back.
    np.testing.assert_allclose(
        (p1[::4][:9] - [ox, oy]) / s, np.c_[np.arange(9), np.zeros(9)], atol=1e-4
    )
    # Linear interpolation half-way between annotations.
    np.testing.assert_allclose((p1[2] - [ox, oy]) / s, [0.5, 0.0], atol=1e-4)
    # ped 1 present 0..3.2 s, ped 2 from 1.6 s; outside presence: nearest present position.
    pres = ds.agent_present[0]
    assert pres[:33, 0].all() and not pres[33:, 0].any()
    assert not pres[:16, 2].any() and pres[16:, 2].all() and pres[:, 1].all()
    np.testing.assert_allclose(ds.agent_pos[0, :16, 2], np.repeat(ds.agent_pos[0, 16:17, 2], 16, 0))
    np.testing.assert_allclose(ds.agent_pos[0, 40, 0], ds.agent_pos[0, 32, 0])
    # groups: ped 99 unknown, lone "3" is no group; agent indices of peds 1, 3, 2 are 0, 1, 2.
    assert m["groups"] == [[[0, 2], [1, 2]]]
    # Destinations: (100, 2) m is far off to the right -> clipped into the right margin.
    assert ds.n_goals == 2 and m["goal_clipped"] == [False, True]
    assert ds.goal_pos[0, 1, 0] == pytest.approx(500 - 12.5)


def test_default_step_makes_walking_speed_one_unit(tmp_path):
    ds = import_eth_ucy(write_scene(tmp_path / "tiny"))
    assert ds.meta["step_seconds"] == pytest.approx(1 / (1.3 * 450 / 8))
    pos, pres = ds.agent_pos[0], ds.agent_present[0]
    step = np.hypot(*(pos[1:] - pos[:-1]).T)  # (A, T-1)
    both = (pres[1:] & pres[:-1]).T
    assert np.median(step[2][both[2]]) == pytest.approx(1.0, abs=1e-3)  # ped 2 at 1.3 m/s
    assert np.median(step[0][both[0]]) == pytest.approx(2.5 / 1.3, abs=1e-3)


def test_windows_padding_and_max_people(tmp_path):
    scene = write_scene(tmp_path / "tiny")
    ds = import_eth_ucy(scene, step_seconds=0.1, window=1.0)
    assert ds.n_games == 5 and ds.length.tolist() == [10, 10, 10, 10, 9]
    assert ds.game_id.tolist() == [0, 1, 2, 3, 4] and ds.n_agents == 3
    assert ds.meta["ped_ids"][0] == [1, 3, -1]  # ped 2 arrives at 1.6 s
    assert not ds.agent_present[0, :, 2].any()
    assert (ds.agent_present[4, 9:] == ds.agent_present[4, 8]).all()  # padded with last step
    # Window 0 has only one member of each group: no groups; window 1 has everyone.
    assert ds.meta["groups"][0] == [] and ds.meta["groups"][1] == [[0, 2], [1, 2]]
    assert ds.meta["window_start_s"] == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0])
    one = import_eth_ucy(scene, step_seconds=0.1, max_people=1)
    assert one.n_agents == 1 and one.meta["ped_ids"] == [[3]]  # present the longest


def test_annotation_hole_is_absence(tmp_path):
    d = tmp_path / "hole"
    d.mkdir()
    rows = [obs_row(f, 1, f / 10, 0.0) for f in (0, 10, 20, 60, 70)]  # 1 s hole after 0.8 s
    rows += [obs_row(0, 2, 0.0, 3.0), obs_row(70, 2, 7.0, 3.0)]
    (d / "obsmat.txt").write_text("".join(rows))
    ds = import_eth_ucy(d, step_seconds=0.1)  # no groups/destinations: goals from exits
    pres = ds.agent_present[0, :, 0]
    assert pres[:9].all() and not pres[9:24].any() and pres[24:].all()
    assert ds.meta["goal_source"] == "exits" and ds.meta["groups"] == [[]]


def test_errors_name_file_and_line(tmp_path):
    with pytest.raises(LfgError) as e:
        import_eth_ucy(tmp_path / "nope")
    assert e.value.field == "scene_dir"
    (tmp_path / "empty").mkdir()
    with pytest.raises(LfgError) as e:
        import_eth_ucy(tmp_path / "empty")
    assert e.value.field == "obsmat" and "not found" in str(e.value)
    bad = write_scene(tmp_path / "bad")
    lines = (bad / "obsmat.txt").read_text().splitlines(keepends=True)
    lines[2] = "30 1 2.0 0.0 0.0 0 0\n"
    (bad / "obsmat.txt").write_text("".join(lines))
    with pytest.raises(LfgError) as e:
        import_eth_ucy(bad)
    assert e.value.field == "obsmat" and "obsmat.txt line 3" in str(e.value)
    lines[2] = "30 1 abc 0 0 0 0 0\n"
    (bad / "obsmat.txt").write_text("".join(lines))
    with pytest.raises(LfgError, match="line 3"):
        import_eth_ucy(bad)
    write_scene(bad, groups="1 x\n")
    with pytest.raises(LfgError) as e:
        import_eth_ucy(bad)
    assert e.value.field == "groups" and "groups.txt line 1" in str(e.value)
    with pytest.raises(LfgError) as e:
        import_eth_ucy(write_scene(tmp_path / "ok"), window=0)
    assert e.value.field == "window"


@pytest.mark.skipif(not (REAL / "zara01").is_dir(), reason="real ETH/UCY data not available")
def test_real_zara01_slice():
    ds = import_eth_ucy(REAL / "zara01", time_range=(0.0, 40.0), window=20.0)
    ds.validate()
    m = ds.meta
    assert ds.n_games == 2 and (ds.length == ds.length[0]).all()
    assert ds.length[0] == round(20 / m["step_seconds"])
    pres = ds.agent_present & ds.valid[:, :, None]
    pos = ds.agent_pos[pres]
    assert (pos >= 0).all() and (pos <= 500).all()
    # People enter and leave: presence varies over time, and padded slots are never present.
    counts = pres.sum(axis=2)
    assert counts.min() < counts.max()
    for g in range(ds.n_games):
        ids = np.array(m["ped_ids"][g])
        assert not pres[g][:, ids < 0].any()
    # Resampled speed: zara walkers (~1.2 m/s) move about 1 unit per step.
    p = ds.agent_pos
    both = pres[:, 1:] & pres[:, :-1]
    speed = np.hypot(*(p[:, 1:] - p[:, :-1])[both].T)
    assert 0.7 < np.median(speed) < 1.2
    # Groups map back to lines of groups.txt.
    lines = [
        set(map(int, ln.split()))
        for ln in (REAL / "zara01/groups.txt").read_text().splitlines()
        if ln.strip()
    ]
    assert sum(len(gr) for gr in m["groups"]) > 0
    for g, groups in enumerate(m["groups"]):
        for grp in groups:
            peds = {m["ped_ids"][g][a] for a in grp}
            assert any(peds <= line for line in lines)
