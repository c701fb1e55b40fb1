"""Tests of the graph overlay's readability: arrows, legend, initiators, robots, zoom, labels."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from lfg.data.dataset import Dataset
from lfg.errors import LfgError
from lfg.render import draw_frame, game_view, render_game
from lfg.render.draw import (
    ARROW,
    BACKGROUND,
    GOAL_ARROW,
    HUMAN_FILL,
    INITIATOR,
    LEGEND_BG,
    ROBOT_FILL,
)
from lfg.render.game import crowd_glyph_scale
from lfg.render.layout import agents_view, label_candidates, place_labels

S = 500  # px; with the default 500-unit canvas view 1 unit = 1 px


def mask(img: np.ndarray, color: tuple[int, int, int], tol: int = 20) -> np.ndarray:
    """(H, W) bool: pixels within `tol` of `color` in every channel."""
    return np.all(np.abs(img.astype(int) - np.array(color)) <= tol, axis=-1)


def frame(
    pos: list[tuple[float, float]],
    edges=None,
    goals=((250.0, 480.0),),
    robot=None,
    **kw,
) -> np.ndarray:
    """One still frame of agents at `pos` (canvas view, no trails, no labels unless asked)."""
    p = np.array(pos, dtype=float)[None]
    is_robot = np.zeros(len(pos), bool) if robot is None else np.asarray(robot)
    g = np.array(goals, dtype=float).reshape(-1, 2)
    kw = {"labels": False, "trail": False, "size": S, **kw}
    return draw_frame(p, 0, g, np.ones(len(g), bool), is_robot, edges=edges, **kw)


def test_arrow_pixels_lie_on_the_segment_with_the_head_at_the_leader():
    follower, leader = np.array([100.0, 250.0]), np.array([400.0, 250.0])
    img = frame([tuple(follower), tuple(leader)], edges=[(0, 1, 1.0)], legend=False)
    rows, cols = np.nonzero(mask(img, ARROW))
    assert len(rows) > 500
    # On the segment: within the head's half-width of the line, between the two agents.
    assert np.abs(rows - 250).max() <= 13
    assert cols.min() >= follower[0] and cols.max() <= leader[0] - 12  # stops at the glyph
    # The head (wide) is at the leader's end, the shaft (narrow) at the follower's.
    spread = {c: np.ptp(rows[cols == c]) for c in (150, 250, 370, 375, 380)}
    assert max(spread[370], spread[375], spread[380]) > 2.5 * max(spread[150], spread[250])
    # Thicker than the old 1-4.5 px lines: the shaft of a score-1 arrow is >= 4 px.
    assert spread[250] >= 4


def test_diagonal_arrow_stays_on_its_segment_and_outline_is_light():
    a, b = np.array([100.0, 100.0]), np.array([350.0, 400.0])
    img = frame([tuple(a), tuple(b)], edges=[(0, 1, 0.6)], legend=False)
    rows, cols = np.nonzero(mask(img, ARROW, tol=50))  # 0.8 opaque at score 0.6
    pts = np.column_stack([cols, S - rows]).astype(float)  # back to the plane (y up)
    u = (b - a) / np.hypot(*(b - a))
    rel = pts - a
    off = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
    along = rel @ u
    assert len(pts) > 300 and off.max() <= 14
    assert along.min() >= 0 and along.max() <= np.hypot(*(b - a))
    # The head's end is the point of the arrow nearest the leader.
    assert along.max() > np.hypot(*(b - a)) - 20


def test_goal_arrows_are_dashed_and_green():
    img = frame([(100.0, 250.0)], edges=[(0, 1, 1.0)], goals=((400.0, 250.0),), legend=False)
    assert not mask(img, ARROW).any()
    row = mask(img, GOAL_ARROW)[250, 120:360]
    assert row.mean() > 0.4
    assert np.count_nonzero(np.diff(row.astype(int))) >= 6  # at least 3 gaps


def test_arrow_to_a_goal_outside_the_view_ends_at_the_border():
    img = frame(
        [(100.0, 250.0), (200.0, 250.0)],
        edges=[(1, 2, 1.0)],
        goals=((480.0, 250.0),),
        legend=False,
        view=(50.0, 200.0, 250.0, 300.0),
    )
    h, w = img.shape[:2]
    cols = np.nonzero(mask(img, GOAL_ARROW))[1]
    assert cols.max() > w - 12 and cols.max() < w  # the head just inside the right edge


def legend_box(img: np.ndarray) -> tuple[int, int, int, int] | None:
    """(row0, col0, row1, col1) of the legend's background pixels, None if there are none."""
    m = mask(img, LEGEND_BG, tol=2) & ~mask(img, BACKGROUND, tol=2)
    if m.sum() < 500:
        return None
    rows, cols = np.nonzero(m)
    return rows.min(), cols.min(), rows.max(), cols.max()


def test_legend_is_in_a_free_corner():
    # Agents crowd the top-right corner (where the legend goes first): it moves elsewhere.
    crowd = [(420.0 + 20 * (i % 3), 420.0 + 20 * (i // 3)) for i in range(9)]
    img = frame(crowd, edges=[(i, 0, 0.8) for i in range(1, 9)], robot=np.arange(9) == 4)
    box = legend_box(img)
    assert box is not None
    r0, c0, r1, c1 = box
    assert (r1 - r0) * (c1 - c0) < 0.15 * S * S
    near = [min(r0, S - 1 - r1), min(c0, S - 1 - c1)]
    assert max(near) <= 12  # touches a corner's two edges, up to the inset
    assert not (r0 < 100 and c1 > S - 100)  # not the crowded top-right corner
    assert mask(img, HUMAN_FILL).sum() > 9 * 80  # every agent still shows


def test_legend_only_with_edges_unless_asked():
    pos = [(100.0, 100.0), (300.0, 300.0)]
    assert legend_box(frame(pos)) is None
    assert legend_box(frame(pos, legend=True)) is not None
    assert legend_box(frame(pos, edges=[])) is not None
    assert legend_box(frame(pos, edges=[(0, 1, 0.5)], legend=False)) is None
    with pytest.raises(LfgError) as e:
        frame(pos, edges=[], legend_corner="middle")
    assert e.value.field == "legend_corner"


def ring_pixels(img: np.ndarray, center: tuple[float, float]) -> int:
    """INITIATOR-coloured pixels within 25 px of a plane point (canvas view)."""
    r, c = int(S - center[1]), int(center[0])
    return int(mask(img, INITIATOR, tol=30)[r - 25 : r + 26, c - 25 : c + 26].sum())


def test_initiators_are_ringed_and_followers_are_not():
    pos = [(100.0, 100.0), (250.0, 100.0), (400.0, 300.0)]
    # 1 follows 0; 0 has no leader; 2 follows a goal: 0 and 2 are initiators.
    img = frame(pos, edges=[(1, 0, 0.9), (2, 3, 0.7)], legend=False)
    assert ring_pixels(img, pos[0]) > 40 and ring_pixels(img, pos[2]) > 40
    assert ring_pixels(img, pos[1]) == 0
    # No graph: no rings; an explicit mask wins over the edges.
    assert all(ring_pixels(frame(pos), p) == 0 for p in pos)
    marked = frame(pos, edges=[(1, 0, 0.9)], initiators=np.array([False, True, False]))
    assert ring_pixels(marked, pos[1]) > 40 and ring_pixels(marked, pos[0]) == 0


def test_robot_shape_differs_from_a_person():
    # Same place, same heading (up): a robot's rear corners are filled, a person's are not.
    c = (250.0, 250.0)
    person = frame([c], robot=[False], goals=())
    robot = frame([c], robot=[True], goals=())
    r, col = int(S - c[1]), int(c[0])
    rear = [(r + 8, col - 7), (r + 8, col + 7)]  # 0.7 r behind, 0.6 r to the sides
    assert all(mask(robot[None, rr, cc], ROBOT_FILL, tol=40).all() for rr, cc in rear)
    assert all(mask(person[None, rr, cc], BACKGROUND, tol=40).all() for rr, cc in rear)
    assert mask(robot, ROBOT_FILL).sum() > 1.2 * mask(person, HUMAN_FILL).sum()


def strip_dataset() -> Dataset:
    """10 agents walking in a 2900 x 100 strip, fitted into the 500-unit canvas."""
    t, a = 20, 10
    raw = np.zeros((t, a, 2))
    raw[:, :, 0] = np.linspace(0.0, 2700.0, a)[None] + 10.0 * np.arange(t)[:, None]
    raw[:, :, 1] = 50.0 + 45.0 * np.sin(np.arange(a))[None]
    scale = 460.0 / 2900.0  # the importer's fit: the long side spans the canvas less margins
    pos = 250.0 + scale * (raw - np.array([1450.0, 50.0]))
    return Dataset(
        agent_pos=pos[None].astype(np.float32),
        agent_present=np.ones((1, t, a), bool),
        goal_pos=np.array([[[480.0, 250.0]]], np.float32),
        goal_alive=np.ones((1, t, 1), bool),
        leader=np.full((1, t, a), -1, np.int16),
        action=np.full((1, t, a), -1, np.int8),
        length=np.array([t], np.int32),
        game_id=np.array([0]),
        is_robot=np.zeros(a, bool),
    )


def covered_share(path) -> float:
    """Share of the image inside the box around the agents' (orange) pixels."""
    with Image.open(path) as im:
        img = np.asarray(im.convert("RGB"))
    rows, cols = np.nonzero(mask(img, HUMAN_FILL))
    return (np.ptp(rows) + 1) * (np.ptp(cols) + 1) / (img.shape[0] * img.shape[1])


def test_zoomed_view_makes_a_thin_strip_fill_the_picture(tmp_path):
    ds = strip_dataset()
    zoom = render_game(ds, 0, tmp_path / "zoom.png")
    full = render_game(ds, 0, tmp_path / "full.png", view="canvas")
    assert covered_share(zoom) > 2.5 * covered_share(full)
    with Image.open(zoom) as im:
        w, h = im.size
    assert 3.0 < w / h <= 4.05 and abs(w * h / S**2 - 1) < 0.02
    # The view holds every agent over the whole game, so frames do not jump.
    x0, y0, x1, y1 = game_view(ds, 0)
    assert (ds.agent_pos[0, ..., 0] > x0).all() and (ds.agent_pos[0, ..., 0] < x1).all()
    assert (ds.agent_pos[0, ..., 1] > y0).all() and (ds.agent_pos[0, ..., 1] < y1).all()
    with pytest.raises(LfgError) as e:
        render_game(ds, 0, tmp_path / "x.png", view="agent")
    assert e.value.field == "view"


def test_agents_view_keeps_aspect_bounds_and_a_minimum_size():
    pts = np.array([[0.0, 0.0], [1000.0, 10.0]])
    x0, y0, x1, y1 = agents_view(pts, np.ones(2, bool), canvas=500.0)
    assert 3.0 < (x1 - x0) / (y1 - y0) <= 4.0 + 1e-9  # clamped to 4, then a margin
    assert x0 < 0 and x1 > 1000 and y0 < 0 and y1 > 10
    one = agents_view(np.array([[250.0, 250.0]]), np.ones(1, bool), canvas=500.0)
    assert one[2] - one[0] >= 100.0  # one agent is not blown up
    assert agents_view(pts, np.zeros(2, bool), canvas=500.0) is None


def test_labels_of_close_agents_do_not_overlap():
    rng = np.random.default_rng(3)
    centers = 250 + rng.uniform(-20, 20, (12, 2))  # 12 glyphs of radius 12 px, nearly stacked
    wh = np.tile([14.0, 10.0], (12, 1))
    wh[3] = [40.0, 10.0]  # a long id
    glyphs = np.column_stack([centers - 12, centers + 12])
    cands = [label_candidates(c, s, 13.0) for c, s in zip(centers, wh, strict=True)]
    boxes = place_labels(cands, wh, glyphs, (0.0, 0.0, 500.0, 500.0))
    for i in range(len(boxes)):
        for j in range(i):
            a, b = boxes[i], boxes[j]
            assert min(a[2], b[2]) <= max(a[0], b[0]) or min(a[3], b[3]) <= max(a[1], b[1])
    assert np.allclose(boxes[:, 2:] - boxes[:, :2], wh)
    # A lone label takes the preferred spot: up and right of its glyph, clear of it.
    lone = place_labels([cands[0]], wh[:1], glyphs[:1], (0.0, 0.0, 500.0, 500.0))[0]
    assert lone[0] >= glyphs[0, 2] and lone[3] <= glyphs[0, 1]


def test_labels_stay_inside_the_picture():
    c = np.array([[495.0, 5.0]])  # top-right corner: the preferred spot is off the picture
    boxes = place_labels(
        [label_candidates(c[0], np.array([20.0, 10.0]), 13.0)],
        np.array([[20.0, 10.0]]),
        np.zeros((0, 4)),
        (0.0, 0.0, 500.0, 500.0),
    )
    assert boxes[0, 0] >= 0 and boxes[0, 1] >= 0 and boxes[0, 2] <= 500 and boxes[0, 3] <= 500


def test_crowded_frame_with_labels_and_scores_renders():
    rng = np.random.default_rng(0)
    pos = [tuple(p) for p in 250 + rng.uniform(-60, 60, (30, 2))]
    edges = [(i, int(rng.integers(0, i)), float(rng.uniform())) for i in range(1, 30)]
    img = frame(pos, edges=edges, labels=True, edge_scores=True, robot=np.arange(30) < 3)
    assert img.shape == (S, S, 3)
    names = [f"id{i}" for i in range(30)]
    assert frame(pos, labels=True, agent_labels=names).shape == (S, S, 3)
    with pytest.raises(LfgError):
        frame(pos, labels=True, agent_labels=names[:3])


def test_glyphs_shrink_in_a_dense_group_only():
    ds = strip_dataset()
    assert crowd_glyph_scale(ds, 0, game_view(ds, 0), S) == 1.0  # ~46 units apart
    dense = Dataset(
        agent_pos=ds.agent_pos * 0.02,  # the same walk in body lengths: ~1 unit apart
        agent_present=ds.agent_present,
        goal_pos=ds.goal_pos,
        goal_alive=ds.goal_alive,
        leader=ds.leader,
        action=ds.action,
        length=ds.length,
        game_id=ds.game_id,
        is_robot=ds.is_robot,
    )
    assert crowd_glyph_scale(dense, 0, None, S) == pytest.approx(0.4)
    x0, _, x1, _ = game_view(dense, 0)
    assert x1 - x0 < 30  # zoomed to the group although it is far below 20% of the canvas
