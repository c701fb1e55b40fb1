"""Tests of lfg.render: pixel colours at flipped-y positions, headings, arrows, files."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from lfg.data.dataset import Dataset
from lfg.errors import LfgError
from lfg.render import draw_frame, frame_steps, render_game, render_grid, render_state
from lfg.render.draw import GOAL_ARROW, GOAL_FILL, HUMAN_FILL, ROBOT_FILL

SIZE = 200  # px for a 500-unit canvas: 1 unit = 0.4 px


def pix(x: float, y: float) -> tuple[int, int]:
    """(row, col) of plane point (x, y) in a SIZE image (y flipped)."""
    return int((500 - y) * SIZE / 500), int(x * SIZE / 500)


def close(rgb: np.ndarray, want: tuple[int, int, int], tol: int = 12) -> bool:
    return bool(np.all(np.abs(rgb.astype(int) - np.array(want)) <= tol))


GOALS = np.array([[100.0, 400.0], [400.0, 420.0]])
IS_ROBOT = np.array([False, True])


def still(human=(300.0, 100.0), robot=(400.0, 250.0), steps: int = 3) -> np.ndarray:
    """(steps, 2, 2) positions of a human and a robot that do not move."""
    return np.tile(np.array([human, robot]), (steps, 1, 1))


def test_frame_shape_and_colours_at_flipped_positions():
    img = draw_frame(still(), 2, GOALS, np.array([True, True]), IS_ROBOT, size=SIZE, labels=False)
    assert img.shape == (SIZE, SIZE, 3) and img.dtype == np.uint8
    assert close(img[pix(100, 400)], GOAL_FILL)
    assert close(img[pix(300, 100)], HUMAN_FILL)
    assert close(img[pix(400, 250)], ROBOT_FILL)
    # Unflipped rows would put the goal at y=100: that spot is background.
    assert close(img[int(400 * SIZE / 500), int(100 * SIZE / 500)], (255, 255, 255))
    assert close(img[0, 0], (255, 255, 255))


def test_captured_goal_is_faint():
    img = draw_frame(still(), 2, GOALS, np.array([True, False]), IS_ROBOT, size=SIZE, labels=False)
    faint = img[pix(400, 420)].astype(int)
    assert not close(faint, GOAL_FILL, tol=40)
    assert faint[1] > faint[0] and faint[1] > faint[2] and faint.min() > 150  # light green


def test_triangle_points_along_recent_motion():
    pos = np.zeros((10, 1, 2))
    pos[:, 0, 0] = 240 + np.arange(10)  # moving right (+x)
    pos[:, 0, 1] = 250
    img = draw_frame(
        pos,
        9,
        GOALS,
        np.array([True, True]),
        np.array([False]),
        size=500,
        labels=False,
        trail=False,
    )
    r, c = 500 - 250, 249
    assert close(img[r, c + 9], HUMAN_FILL)  # near the tip (11 px ahead)
    assert close(img[r, c - 10], (255, 255, 255))  # behind the base (7 px back)
    up = draw_frame(
        pos[:1], 0, GOALS, np.array([True, True]), np.array([False]), size=500, labels=False
    )  # no motion: points up (toward smaller rows)
    r, c = 250, 240
    assert close(up[r - 9, c], HUMAN_FILL) and close(up[r + 10, c], (255, 255, 255))


def test_trail_absent_agent_and_arrow():
    pos = np.zeros((50, 2, 2))
    pos[:, 0] = np.stack([100 + 4 * np.arange(50), np.full(50, 100.0)], axis=1)  # human walks right
    pos[:, 1] = [400.0, 400.0]
    present = np.ones((50, 2), dtype=bool)
    present[:, 1] = False
    img = draw_frame(
        pos,
        49,
        GOALS,
        np.array([True, True]),
        IS_ROBOT,
        agent_present=present,
        size=500,
        labels=False,
    )
    trail_row = img[400, 100:280]  # y=100 -> row 400
    assert (np.abs(trail_row.astype(int) - [255, 255, 255]).sum(axis=1) > 60).sum() > 40
    assert close(img[100, 400], (255, 255, 255))  # absent robot not drawn
    edge = draw_frame(
        pos,
        49,
        GOALS,
        np.array([True, True]),
        IS_ROBOT,
        size=500,
        labels=False,
        trail=False,
        edges=[(0, 2, 1.0)],
    )  # human -> goal g1 at (100, 400): a dashed green arrow
    a, b = np.array([296.0, 100.0]), GOALS[0]
    along = [a + s * (b - a) for s in np.linspace(0.2, 0.8, 60)]
    hits = [close(edge[int(500 - p[1]), int(p[0])], GOAL_ARROW, tol=30) for p in along]
    assert 0.3 < np.mean(hits) < 0.95  # mostly dashes, some gaps


@pytest.mark.parametrize("bad", [[(0, 0, 0.5)], [(0, 9, 0.5)], [(5, 1, 0.5)]])
def test_bad_edges_raise(bad):
    with pytest.raises(LfgError) as e:
        draw_frame(still(), 2, GOALS, np.array([True, True]), IS_ROBOT, size=SIZE, edges=bad)
    assert e.value.field == "edges"


def test_render_state_matches_draw_frame():
    hist = still(steps=4)
    img = render_state(hist[-1], hist[:-1], GOALS, np.array([True, True]), IS_ROBOT, size=SIZE)
    assert img.shape == (SIZE, SIZE, 3) and img.dtype == np.uint8
    assert close(img[pix(400, 250)], ROBOT_FILL)
    assert render_state(
        hist[-1], None, GOALS, np.array([True, True]), IS_ROBOT, size=SIZE
    ).shape == (
        SIZE,
        SIZE,
        3,
    )


@pytest.fixture
def dataset() -> Dataset:
    g, t, a, m = 2, 40, 2, 2
    pos = np.zeros((g, t, a, 2), np.float32)
    steps = np.arange(t)
    pos[:, :, 0, 0] = 100 + 5 * steps
    pos[:, :, 0, 1] = 100
    pos[:, :, 1, 0] = 400
    pos[:, :, 1, 1] = 100 + 5 * steps
    alive = np.ones((g, t, m), bool)
    alive[:, 30:, 0] = False
    return Dataset(
        agent_pos=pos,
        agent_present=np.ones((g, t, a), bool),
        goal_pos=np.tile(GOALS.astype(np.float32), (g, 1, 1)),
        goal_alive=alive,
        leader=np.full((g, t, a), -1, np.int16),
        action=np.full((g, t, a), -1, np.int8),
        length=np.array([40, 25], np.int32),
        game_id=np.array([10, 11]),
        is_robot=IS_ROBOT,
    )


def test_gif_has_several_frames_and_png_is_final_frame(dataset, tmp_path):
    gif = render_game(
        dataset, 0, tmp_path / "g.gif", stride=5, size=SIZE, edges_fn=lambda t: [(0, 1, t / 40)]
    )
    with Image.open(gif) as im:
        assert im.n_frames == len(frame_steps(40, 5)) == 9
        # Zoomed to the agents (a 300 x 195 box): about SIZE^2 pixels, wider than high.
        w, h = im.size
        assert w > h and abs(w * h / SIZE**2 - 1) < 0.03
    full = render_game(dataset, 0, tmp_path / "f.gif", stride=5, size=SIZE, view="canvas")
    with Image.open(full) as im:
        assert im.size == (SIZE, SIZE)
    full.unlink()
    png = render_game(dataset, 1, tmp_path / "g.png", size=SIZE, view="canvas")
    with Image.open(png) as im:
        final = np.asarray(im.convert("RGB"))
    assert close(final[pix(400, 100 + 5 * 24)], ROBOT_FILL)  # robot at its step-24 position
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.gif", "g.png"]


def test_frame_steps_downsamples_long_games():
    steps = frame_steps(1000)
    assert len(steps) <= 101 and steps[0] == 0 and steps[-1] == 999 and steps[1] == 10


def test_bad_extension_and_game_leave_no_file(dataset, tmp_path):
    with pytest.raises(LfgError) as e:
        render_game(dataset, 0, tmp_path / "g.mp4")
    assert e.value.field == "out" and ".gif, .png" in str(e.value)
    with pytest.raises(LfgError) as e:
        render_game(dataset, 7, tmp_path / "g.gif")
    assert e.value.field == "game" and "0..1" in str(e.value)

    def boom(t: int):
        raise RuntimeError("edges failed")

    with pytest.raises(RuntimeError):
        render_game(dataset, 0, tmp_path / "g.gif", size=SIZE, edges_fn=boom)
    assert list(tmp_path.iterdir()) == []  # no partial or temporary file


def test_render_grid(dataset, tmp_path):
    out = render_grid(dataset, tmp_path / "sheet.png", cols=2, size=100)
    with Image.open(out) as im:
        assert im.size == (2 * 104 + 4, 104 + 4)
    with pytest.raises(LfgError):
        render_grid(dataset, tmp_path / "sheet.gif")
