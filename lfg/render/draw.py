"""Draw one game state as an RGB image (NumPy + Pillow), in the style of the paper's figures.

Goals are green circles (captured goals faint), humans orange triangles pointing along their
recent heading, robots black squares with a pointed front, with dashed trails of past
positions and labels placed so that they do not overlap: agents are numbered from 1 and
goals are g1..gM, as in the paper's Fig. 2/9. Optional leader-follower edges are arrows
from a follower to its leader (solid blue to an agent, dashed green to a goal) with a white
outline, thicker and more opaque the higher the score; initiators (agents that follow no
agent) get a magenta ring, and a legend box explains the marks.

Coordinates: the game plane has y pointing up; images have y pointing down. A frame shows a
`view` rectangle of the plane (default the whole `canvas` x `canvas` plane, where a point
(x, y) lands at pixel column x * size / canvas, row (canvas - y) * size / canvas).
Glyph, arrow and text sizes are in pixels of a 500 px picture, scaled with the picture's
size, not with the view, so they stay readable when the view is zoomed in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from lfg.errors import LfgError
from lfg.render.layout import (
    View,
    check_view,
    clamp_aspect,
    image_shape,
    label_candidates,
    place_labels,
)

# One edge of a leader-follower graph: (follower agent index, leader column, score in [0, 1]).
# Leader columns are agents 0..A-1, then goals A..A+M-1 (the convention of lfg.data).
Edge = tuple[int, int, float]

BACKGROUND = (255, 255, 255)
GOAL_FILL = (60, 170, 75)
GOAL_EDGE = (25, 110, 40)
HUMAN_FILL = (255, 140, 0)
HUMAN_EDGE = (190, 95, 0)
ROBOT_FILL = (0, 0, 0)
ROBOT_EDGE = (0, 0, 0)
ARROW = (35, 65, 160)
GOAL_ARROW = (20, 125, 55)
HALO = (255, 255, 255)
INITIATOR = (215, 25, 130)
LEGEND_BG = (236, 239, 244)
LEGEND_EDGE = (150, 155, 165)
TEXT = (40, 40, 40)
# A captured goal keeps this fraction of its colour (the rest is background).
CAPTURED_ALPHA = 0.22
# Supersampling factor: drawing at 2x then downsampling gives smooth edges (Pillow's
# primitives are not antialiased) while shape interiors keep their exact colour.
SUPERSAMPLE = 2
# Heading = displacement over this many past steps (falls back to older motion if none).
HEADING_LOOKBACK = 5
# Legend corners in the order they are tried (the grid's caption sits top left).
CORNERS = ("tr", "br", "bl", "tl")


def _blend(color: tuple[int, int, int], alpha: float) -> tuple[int, int, int]:
    """`color` at opacity `alpha` over the white background."""
    r, g, b = (
        int(round(alpha * c + (1 - alpha) * w)) for c, w in zip(color, BACKGROUND, strict=True)
    )
    return r, g, b


@lru_cache(maxsize=16)
def _font(px: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Pillow's bundled font at `px` pixels (bitmap fallback if FreeType is missing)."""
    try:
        return ImageFont.load_default(size=px)
    except (TypeError, OSError):  # Pillow without FreeType: fixed-size bitmap font
        return ImageFont.load_default()


def _as_presence(agent_present: np.ndarray | None, t_len: int, n_agents: int) -> np.ndarray:
    """Normalise `agent_present` ((A,), (T, A) or None) to a (T, A) bool mask."""
    if agent_present is None:
        return np.ones((t_len, n_agents), dtype=bool)
    present = np.asarray(agent_present, dtype=bool)
    if present.shape == (n_agents,):
        # Only the current presence is known: trails are drawn for agents present now.
        return np.broadcast_to(present, (t_len, n_agents))
    if present.shape == (t_len, n_agents):
        return present
    raise LfgError(
        "agent_present",
        f"expected shape ({n_agents},) or ({t_len}, {n_agents}), got {present.shape}",
    )


def _headings(pos: np.ndarray, present: np.ndarray, t: int) -> np.ndarray:
    """(A, 2) unit headings (math y-up) at step t from recent motion; (0, 1) = up if none.

    pos: (T, A, 2); present: (T, A) bool. Agents absent at t keep (0, 1) (not drawn).
    """
    n_agents = pos.shape[1]
    out = np.tile(np.array([0.0, 1.0]), (n_agents, 1))
    for a in np.flatnonzero(present[t]):
        back = max(0, t - HEADING_LOOKBACK)
        d = pos[t, a] - pos[back, a]
        if np.hypot(*d) < 1e-6:
            # Not moving lately: use the last step at which the agent was elsewhere.
            past = np.flatnonzero(present[:t, a] & (np.hypot(*(pos[:t, a] - pos[t, a]).T) > 1e-6))
            if past.size == 0:
                continue
            d = pos[t, a] - pos[past[-1], a]
        out[a] = d / np.hypot(*d)
    return out


def _dashed(
    draw: ImageDraw.ImageDraw,
    pts: np.ndarray,
    dash: float,
    gap: float,
    fill: tuple[int, int, int],
    width: int,
) -> None:
    """Draw polyline `pts` ((K, 2) pixels) dashed: chords of length `dash`, then `gap`."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-9])  # repeated points break np.interp
    pts = pts[keep]
    if len(pts) < 2:
        return
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    starts = np.arange(0.0, s[-1], dash + gap)
    ends = np.minimum(starts + dash, s[-1])
    x0, y0 = np.interp(starts, s, pts[:, 0]), np.interp(starts, s, pts[:, 1])
    x1, y1 = np.interp(ends, s, pts[:, 0]), np.interp(ends, s, pts[:, 1])
    for a, b, c, d in zip(x0, y0, x1, y1, strict=True):
        draw.line([(a, b), (c, d)], fill=fill, width=width)


def _check_edges(edges: Sequence[Edge], n_agents: int, n_goals: int) -> list[Edge]:
    """Validate `edges` against the entity counts; return them as (int, int, float)."""
    out = []
    for e in edges:
        try:
            f, lead, w = int(e[0]), int(e[1]), float(e[2])
        except (TypeError, ValueError, IndexError):
            raise LfgError(
                "edges", f"expected (follower, leader, weight) tuples, got {e!r}"
            ) from None
        if not 0 <= f < n_agents:
            raise LfgError("edges", f"follower {f} out of range; allowed 0..{n_agents - 1}")
        if not 0 <= lead < n_agents + n_goals:
            raise LfgError(
                "edges", f"leader column {lead} out of range; allowed 0..{n_agents + n_goals - 1}"
            )
        if f == lead:
            raise LfgError("edges", f"agent {f} cannot follow itself")
        if not np.isfinite(w):
            raise LfgError("edges", f"weight of edge {f}->{lead} is not finite")
        out.append((f, lead, w))
    return out


@lru_cache(maxsize=4096)
def _text_wh(text: str, px: int) -> tuple[float, float]:
    """(width, height) in pixels of `text` at font size `px`, anchored left-top."""
    left, top, right, bottom = _font(px).getbbox(text, anchor="lt")
    return float(right - left), float(bottom - top)


@dataclass(frozen=True)
class Geometry:
    """How plane coordinates map to the supersampled image of one frame."""

    view: View  # the plane rectangle shown, aspect-clamped
    height: int  # output image height (px)
    width: int  # output image width (px)
    scale: float  # supersampled px per plane unit
    offset: tuple[float, float]  # supersampled px of the view's top-left corner
    unit: float  # supersampled px per px of a 500 px picture

    @property
    def big(self) -> tuple[int, int]:
        """(width, height) of the supersampled image."""
        return self.width * SUPERSAMPLE, self.height * SUPERSAMPLE

    def px(self, xy: np.ndarray) -> np.ndarray:
        """Plane (..., 2) y-up -> supersampled pixel (..., 2) y-down."""
        xy = np.asarray(xy, dtype=np.float64)
        x0, _, _, y1 = self.view
        return np.stack(
            [
                self.offset[0] + (xy[..., 0] - x0) * self.scale,
                self.offset[1] + (y1 - xy[..., 1]) * self.scale,
            ],
            axis=-1,
        )


def frame_geometry(view: View | None, canvas: float, size: int) -> Geometry:
    """The mapping of a frame of `view` (None: the whole canvas) with about size^2 pixels."""
    v = clamp_aspect(check_view((0.0, 0.0, canvas, canvas) if view is None else view))
    height, width = image_shape(v, size)
    bw, bh = width * SUPERSAMPLE, height * SUPERSAMPLE
    w, h = v[2] - v[0], v[3] - v[1]
    k = min(bw / w, bh / h)
    return Geometry(
        view=v,
        height=height,
        width=width,
        scale=k,
        offset=((bw - w * k) / 2, (bh - h * k) / 2),
        unit=math.sqrt(bw * bh) / 500.0,
    )


def _legend_items(has_edges: bool, n_goals: int, any_robot: bool) -> list[tuple[str, str]]:
    """(mark, text) rows of the legend for what a frame can show."""
    items = []
    if has_edges:
        items.append(("arrow", "follows"))
        if n_goals:
            items.append(("goal_arrow", "follows goal"))
        items.append(("initiator", "initiator"))
    items.append(("person", "person"))
    if any_robot:
        items.append(("robot", "robot"))
    if n_goals:
        items.append(("goal", "goal"))
    return items


@dataclass(frozen=True)
class _LegendLayout:
    cols: int
    rows: int
    col_w: float
    row_h: float
    pad: float
    sample_w: float
    font_px: int
    w: float
    h: float


def _legend_layout(geom: Geometry, items: list[tuple[str, str]]) -> _LegendLayout:
    """Box size and grid of the legend (supersampled px); wide pictures get more columns."""
    u = geom.unit
    aspect = geom.width / geom.height
    cols = min(len(items), 1 if aspect < 1.6 else 2 if aspect < 2.6 else 3)
    rows = math.ceil(len(items) / cols)
    font_px = max(8, round(11 * u))
    pad, sample_w, row_h = 6 * u, 26 * u, 16 * u
    text_w = max(_text_wh(text, font_px)[0] for _, text in items)
    col_w = sample_w + 5 * u + text_w
    w = 2 * pad + cols * col_w + (cols - 1) * 10 * u
    return _LegendLayout(cols, rows, col_w, row_h, pad, sample_w, font_px, w, rows * row_h + pad)


def _corner_box(geom: Geometry, lay: _LegendLayout, corner: str) -> np.ndarray:
    """(4,) legend box (supersampled px) in `corner` ("tr", "br", "bl" or "tl")."""
    bw, bh = geom.big
    inset = 6 * geom.unit
    x0 = inset if corner[1] == "l" else bw - inset - lay.w
    y0 = inset if corner[0] == "t" else bh - inset - lay.h
    return np.array([x0, y0, x0 + lay.w, y0 + lay.h])


def _legend_fits(geom: Geometry, lay: _LegendLayout) -> bool:
    """Whether the legend leaves most of the picture free (not on tiny images)."""
    bw, bh = geom.big
    return lay.w <= 0.5 * bw and lay.h <= 0.6 * bh


def pick_legend_corner(
    geom: Geometry,
    points: np.ndarray,
    has_edges: bool,
    n_goals: int,
    any_robot: bool,
) -> str:
    """The corner whose legend box covers the fewest of `points` ((N, 2) plane positions).

    Ties go to the earlier corner of `CORNERS`; glyphs count as covered when the box comes
    within a glyph radius of their centre.
    """
    lay = _legend_layout(geom, _legend_items(has_edges, n_goals, any_robot))
    pts = geom.px(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    r = 14 * geom.unit
    counts = []
    for corner in CORNERS:
        x0, y0, x1, y1 = _corner_box(geom, lay, corner)
        in_x = (pts[:, 0] > x0 - r) & (pts[:, 0] < x1 + r)
        counts.append(int((in_x & (pts[:, 1] > y0 - r) & (pts[:, 1] < y1 + r)).sum()))
    return CORNERS[int(np.argmin(counts))]


def _arrow(
    draw: ImageDraw.ImageDraw,
    a0: np.ndarray,
    tip: np.ndarray,
    width: float,
    unit: float,
    color: tuple[int, int, int, int],
    dashed: bool,
) -> np.ndarray:
    """Arrow a0 -> tip (supersampled px) with a white outline; return the head's (4,) box.

    The head is sized by the shaft `width` and `unit`, not by the arrow's length.
    """
    d = tip - a0
    dist = float(np.hypot(*d))
    if dist < 1e-6:
        return np.array([*tip, *tip])
    u = d / dist
    n = np.array([-u[1], u[0]])
    head_len = min(9 * unit + 2.2 * width, 0.8 * dist)
    head_w = 4.5 * unit + 1.3 * width
    base = tip - u * head_len
    tri = [tuple(tip), tuple(base + n * head_w), tuple(base - n * head_w)]
    halo_w = 3.0 * unit
    halo = (*HALO, min(255, color[3] + 40))
    shaft = np.stack([a0, base + u * min(1.5 * unit, head_len / 2)])  # tuck into the head
    for fill, extra in ((halo, 2 * halo_w), (color, 0.0)):
        w = max(1, round(width + extra))
        if dashed:
            _dashed(draw, shaft, 8 * unit + width, 5 * unit + extra, fill, w)
        else:
            draw.line([tuple(shaft[0]), tuple(shaft[1])], fill=fill, width=w)
        if extra:
            draw.line(tri + [tri[0]], fill=fill, width=max(1, round(extra)), joint="curve")
        draw.polygon(tri, fill=fill)
    corners = np.array(tri)
    return np.concatenate([corners.min(axis=0), corners.max(axis=0)])


def _clip_end(p0: np.ndarray, p1: np.ndarray, box: np.ndarray) -> np.ndarray:
    """The last point of segment p0 -> p1 inside `box` (p1 itself if it is inside)."""
    d = p1 - p0
    t = 1.0
    for axis in (0, 1):
        if d[axis] > 1e-9:
            t = min(t, (box[axis + 2] - p0[axis]) / d[axis])
        elif d[axis] < -1e-9:
            t = min(t, (box[axis] - p0[axis]) / d[axis])
    return p0 + max(0.0, t) * d


def _glyph(
    draw: ImageDraw.ImageDraw,
    c: np.ndarray,
    h: np.ndarray,
    r: float,
    robot: bool,
    unit: float,
) -> None:
    """A person (triangle) or a robot (square with a pointed front) at `c`, heading `h`.

    c: (2,) supersampled px; h: (2,) unit heading in pixel axes (y down); r: radius in px.
    """
    n = np.array([-h[1], h[0]])
    if robot:
        # Pentagon: the square body makes robots tell apart from people by shape alone.
        shape = [(1.0, 0.0), (0.35, 0.75), (-0.75, 0.75), (-0.75, -0.75), (0.35, -0.75)]
        fill, edge = ROBOT_FILL, ROBOT_EDGE
    else:
        shape = [(1.0, 0.0), (-0.6, 0.75), (-0.6, -0.75)]
        fill, edge = HUMAN_FILL, HUMAN_EDGE
    pts = [tuple(c + r * (a * h + b * n)) for a, b in shape]
    draw.polygon(pts, fill=fill, outline=edge, width=max(1, round(unit)))


def _ring(draw: ImageDraw.ImageDraw, c: np.ndarray, r: float, unit: float) -> None:
    """The initiator mark: a ring of radius `r` around `c` (supersampled px)."""
    draw.ellipse(
        [c[0] - r, c[1] - r, c[0] + r, c[1] + r], outline=INITIATOR, width=max(1, round(2.6 * unit))
    )


@lru_cache(maxsize=16)
def _legend_tile(
    lay: _LegendLayout, unit: float, items: tuple[tuple[str, str], ...]
) -> Image.Image:
    """The legend box as an RGB image (supersampled px): one sample mark and text per item.

    Cached: every frame of a GIF shows the same legend.
    """
    u = unit
    tile = Image.new("RGBA", (math.ceil(lay.w), math.ceil(lay.h)), (*LEGEND_BG, 255))
    draw = ImageDraw.Draw(tile)
    draw.rectangle(
        (0, 0, tile.width - 1, tile.height - 1), outline=LEGEND_EDGE, width=max(1, round(u))
    )
    font = _font(lay.font_px)
    for i, (mark, text) in enumerate(items):
        row, col = divmod(i, lay.cols)
        x = lay.pad + col * (lay.col_w + 10 * u)
        cy = lay.pad + (row + 0.5) * lay.row_h - lay.pad / 2
        mid = np.array([x + lay.sample_w / 2, cy])
        if mark in ("arrow", "goal_arrow"):
            color = (*(ARROW if mark == "arrow" else GOAL_ARROW), 255)
            a0, tip = np.array([x + 1 * u, cy]), np.array([x + lay.sample_w, cy])
            _arrow(draw, a0, tip, 3.5 * u, 0.8 * u, color, dashed=mark == "goal_arrow")
        elif mark == "initiator":
            _ring(draw, mid, 6 * u, u)
        elif mark == "goal":
            r = 6 * u
            draw.ellipse(
                [mid[0] - r, cy - r, mid[0] + r, cy + r],
                fill=GOAL_FILL,
                outline=GOAL_EDGE,
                width=max(1, round(1.5 * u)),
            )
        else:
            _glyph(draw, mid, np.array([1.0, 0.0]), 7 * u, mark == "robot", u)
        draw.text((x + lay.sample_w + 5 * u, cy), text, fill=TEXT, font=font, anchor="lm")
    return tile.convert("RGB")


def draw_frame(
    agent_pos_T: np.ndarray,
    t: int,
    goal_pos: np.ndarray,
    goal_alive: np.ndarray,
    is_robot: np.ndarray,
    agent_present: np.ndarray | None = None,
    canvas: float = 500.0,
    size: int = 500,
    trail: bool | int = True,
    edges: Sequence[Edge] | None = None,
    labels: bool = True,
    *,
    view: View | None = None,
    initiators: np.ndarray | None = None,
    legend: bool | None = None,
    legend_corner: str | None = None,
    edge_scores: bool = False,
    agent_labels: Sequence[str] | None = None,
    glyph_scale: float = 1.0,
) -> np.ndarray:
    """Render the game state at step `t` as an (H, W, 3) uint8 RGB image.

    H = W = size for a square view (the default); otherwise H * W is about size^2 and
    W / H is the view's aspect ratio (clamped to [1/4, 4] by growing the view).

    agent_pos_T: (T, A, 2) positions of every agent over time (only steps <= t are used).
    goal_pos: (M, 2); goal_alive: (M,) bool at step t (captured goals are drawn faint).
    is_robot: (A,) bool (robots black squares with a pointed front, humans orange triangles).
    agent_present: (A,) bool at step t, or (T, A) bool over time (trails then skip absences),
        or None (everyone present). Absent agents are not drawn.
    trail: True for the full dashed trail up to t, an int K for the last K steps, False none.
    edges: optional (follower, leader_column, weight) arrows follower -> leader; columns are
        agents 0..A-1 then goals A..A+M-1; width and opacity grow with the weight (clipped
        to [0, 1]). Arrows to goals are dashed green; an arrow to a goal outside the view
        ends at the picture's border.
    labels: draw agent labels and goal names g1..gM, placed so that they do not overlap.
    view: (x0, y0, x1, y1) plane rectangle to show; None: the whole canvas.
    initiators: (A,) bool agents to ring; None: with `edges`, the present agents with no
        edge to an agent (leaderless or following a goal), without `edges`, none.
    legend: draw the legend box; None: when `edges` is given.
    legend_corner: "tr", "br", "bl" or "tl"; None: the one covering the fewest positions
        of agents up to t (trails included).
    edge_scores: print each arrow's weight next to it.
    agent_labels: (A,) label texts; None: "1".."A".
    glyph_scale: factor on the size of agents, goals, rings and arrows (not on text), for
        crowds whose neighbours are closer than a glyph.
    """
    pos = np.asarray(agent_pos_T, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 2:
        raise LfgError("agent_pos_T", f"expected shape (T, A, 2), got {pos.shape}")
    t_len, n_agents = pos.shape[:2]
    if not 0 <= t < t_len:
        raise LfgError("t", f"step {t} out of range; allowed 0..{t_len - 1}")
    goals = np.asarray(goal_pos, dtype=np.float64).reshape(-1, 2)
    n_goals = len(goals)
    alive = np.asarray(goal_alive, dtype=bool)
    if alive.shape != (n_goals,):
        raise LfgError("goal_alive", f"expected shape ({n_goals},), got {alive.shape}")
    robot = np.asarray(is_robot, dtype=bool)
    if robot.shape != (n_agents,):
        raise LfgError("is_robot", f"expected shape ({n_agents},), got {robot.shape}")
    if size < 16:
        raise LfgError("size", f"image size {size} too small; allowed >= 16")
    if not canvas > 0:
        raise LfgError("canvas", f"canvas must be > 0, got {canvas}")
    present = _as_presence(agent_present, t_len, n_agents)
    edge_list = _check_edges(edges, n_agents, n_goals) if edges is not None else []
    if not 0.05 <= glyph_scale <= 4.0:
        raise LfgError("glyph_scale", f"got {glyph_scale}; allowed 0.05..4")
    if legend_corner is not None and legend_corner not in CORNERS:
        raise LfgError("legend_corner", f"got {legend_corner!r}; allowed {', '.join(CORNERS)}")
    names = [str(a + 1) for a in range(n_agents)] if agent_labels is None else list(agent_labels)
    if len(names) != n_agents:
        raise LfgError("agent_labels", f"expected {n_agents} labels, got {len(names)}")
    now = present[t]
    if initiators is None:
        ring = np.zeros(n_agents, dtype=bool)
        if edges is not None:
            ring = now.copy()
            ring[[f for f, lead, _ in edge_list if lead < n_agents]] = False
    else:
        ring = np.asarray(initiators, dtype=bool)
        if ring.shape != (n_agents,):
            raise LfgError("initiators", f"expected shape ({n_agents},), got {ring.shape}")
        ring = ring & now

    geom = frame_geometry(view, canvas, size)
    unit = geom.unit
    big = geom.big
    px = geom.px
    frame_box = np.array([0.0, 0.0, big[0], big[1]])

    img = Image.new("RGB", big, BACKGROUND)
    draw = ImageDraw.Draw(img)
    gu = unit * glyph_scale  # glyph and arrow sizes shrink in crowds, text does not
    r_goal = 11 * gu
    r_agent = 12 * gu
    r_ring = r_agent + 4.5 * gu
    font_px = max(8, round(12 * unit))
    small_px = max(7, round(10 * unit))

    # Goals first: trails and arrows may pass over them.
    goal_px = px(goals)
    for m, (cx, cy) in enumerate(goal_px):
        a = 1.0 if alive[m] else CAPTURED_ALPHA
        draw.ellipse(
            [cx - r_goal, cy - r_goal, cx + r_goal, cy + r_goal],
            fill=_blend(GOAL_FILL, a),
            outline=_blend(GOAL_EDGE, a),
            width=max(1, int(round(1.5 * unit))),
        )

    if trail:
        first = 0 if isinstance(trail, bool | np.bool_) else max(0, t - int(trail))
        for a in range(n_agents):
            mask = present[first : t + 1, a]
            if not mask.any():
                continue
            color = _blend(ROBOT_FILL if robot[a] else HUMAN_FILL, 0.55 if robot[a] else 0.8)
            pts = px(pos[first : t + 1, a])
            # One dashed polyline per contiguous stretch of presence.
            idx = np.flatnonzero(mask)
            breaks = np.flatnonzero(np.diff(idx) > 1)
            for run in np.split(idx, breaks + 1):
                _dashed(draw, pts[run], 5 * unit, 4 * unit, color, max(1, int(round(1.5 * unit))))

    agent_px = px(pos[t])
    score_texts: list[tuple[np.ndarray, np.ndarray, str, int]] = []  # (mid, normal, text, a)
    heads: list[np.ndarray] = []  # arrowhead boxes: labels keep off them
    if edge_list:
        # Arrows go on a transparent layer so their opacity can encode the score.
        layer = Image.new("RGBA", big, (0, 0, 0, 0))
        ldraw = ImageDraw.Draw(layer)
        inner = frame_box + np.array([1, 1, -1, -1]) * 4 * unit
        # Weakest first, so that strong arrows (and their outlines) lie on top.
        for f, lead, w in sorted(edge_list, key=lambda e: (np.clip(e[2], 0, 1), e[0], e[1])):
            if not now[f] or (lead < n_agents and not now[lead]):
                continue  # an absent agent has no arrow
            w = float(np.clip(w, 0.0, 1.0))
            to_goal = lead >= n_agents
            p0 = agent_px[f]
            p1 = goal_px[lead - n_agents] if to_goal else agent_px[lead]
            d = p1 - p0
            dist = float(np.hypot(*d))
            start_gap = (r_ring if ring[f] else r_agent) + 1.5 * gu
            end_gap = (r_goal if to_goal else (r_ring if ring[lead] else r_agent)) + 2 * gu
            if dist <= start_gap + end_gap + 4 * gu:
                continue  # touching: no room for an arrow
            u = d / dist
            a0 = p0 + u * start_gap
            tip = _clip_end(a0, p1 - u * end_gap, inner)
            if float(np.hypot(*(tip - a0))) < 4 * gu:
                continue
            width = (2.0 + 3.0 * w) * gu
            alpha = int(round(255 * (0.5 + 0.5 * w)))
            color = (*(GOAL_ARROW if to_goal else ARROW), alpha)
            heads.append(_arrow(ldraw, a0, tip, width, gu, color, dashed=to_goal))
            if edge_scores:
                score_texts.append(((a0 + tip) / 2, np.array([-u[1], u[0]]), f"{w:.2f}", alpha))
        img.paste(layer, (0, 0), layer)
        draw = ImageDraw.Draw(img)

    for a in np.flatnonzero(ring):
        _ring(draw, agent_px[a], r_ring, gu)

    heading = _headings(pos, present, t)
    for a in np.flatnonzero(now):
        h = np.array([heading[a, 0], -heading[a, 1]])  # y-up heading -> y-down pixels
        _glyph(draw, agent_px[a], h, r_agent, bool(robot[a]), gu)

    obstacles = [np.column_stack([agent_px[now] - r_agent, agent_px[now] + r_agent])]
    obstacles.append(np.column_stack([goal_px - r_goal, goal_px + r_goal]))
    obstacles.append(np.reshape(heads, (-1, 4)))
    show_legend = (edges is not None) if legend is None else legend
    if show_legend:
        items = _legend_items(edges is not None, n_goals, bool(robot.any()))
        lay = _legend_layout(geom, items)
        if _legend_fits(geom, lay):
            if legend_corner is None:
                seen = pos[: t + 1][present[: t + 1]]
                legend_corner = pick_legend_corner(
                    geom, seen, edges is not None, n_goals, bool(robot.any())
                )
            box = _corner_box(geom, lay, legend_corner)
            box = np.floor(box)
            img.paste(_legend_tile(lay, unit, tuple(items)), (int(box[0]), int(box[1])))
            obstacles.append(box[None])

    texts: list[tuple[str, int, tuple[int, ...]]] = []
    cands: list[np.ndarray] = []
    anchors: list[np.ndarray | None] = []
    if labels:
        for m in range(n_goals):
            wh = _text_wh(f"g{m + 1}", font_px)
            cands.append(label_candidates(goal_px[m], np.array(wh), r_goal + 1 * gu))
            texts.append((f"g{m + 1}", font_px, TEXT))
            anchors.append(None)
        for a in np.flatnonzero(now):
            wh = _text_wh(names[a], font_px)
            cands.append(label_candidates(agent_px[a], np.array(wh), r_agent + 1 * gu))
            texts.append((names[a], font_px, TEXT))
            anchors.append(agent_px[a])
    for mid, n, s, alpha in score_texts:
        tw, th = _text_wh(s, small_px)
        offs = np.array([d * n * (6 * unit + th) for d in (1, -1, 2, -2)])
        cands.append(mid + offs - np.array([tw / 2, th / 2]))
        texts.append((s, small_px, (*ARROW, max(alpha, 200))))
        anchors.append(None)
    if texts:
        wh = np.array([_text_wh(s, p) for s, p, _ in texts])
        boxes = place_labels(cands, wh, np.vstack(obstacles), tuple(frame_box))
        stroke = max(1, round(1.2 * unit))
        for (s, p, fill), box, anchor in zip(texts, boxes, anchors, strict=True):
            if anchor is not None:
                # A label pushed away from its agent gets a thin line back to it.
                c = np.clip(anchor, box[:2], box[2:])
                gap = float(np.hypot(*(c - anchor)))
                if gap > max(2.5 * r_agent, 12 * unit):
                    tail = anchor + (c - anchor) * (r_agent + gu) / gap
                    draw.line([tuple(tail), tuple(c)], fill=LEGEND_EDGE, width=max(1, round(unit)))
            draw.text(
                (box[0], box[1]),
                s,
                fill=fill[:3],
                font=_font(p),
                anchor="lt",
                stroke_width=stroke,
                stroke_fill=HALO,
            )

    img = img.resize((geom.width, geom.height), Image.Resampling.BOX)
    return np.asarray(img, dtype=np.uint8).copy()


def render_state(
    agent_pos: np.ndarray,
    agent_trail: np.ndarray | None,
    goal_pos: np.ndarray,
    goal_alive: np.ndarray,
    is_robot: np.ndarray,
    canvas: float = 500.0,
    size: int = 500,
    *,
    agent_present: np.ndarray | None = None,
    edges: Sequence[Edge] | None = None,
    labels: bool = True,
    view: View | None = None,
) -> np.ndarray:
    """One live game state as an (H, W, 3) uint8 image (for an env's "rgb_array").

    H = W = size with the default view (see `draw_frame` for other views).

    agent_pos: (A, 2) current positions; agent_trail: (K, A, 2) past positions, oldest first
    (None: no trail; the heading then points up). goal_pos: (M, 2); goal_alive: (M,) bool;
    is_robot: (A,) bool; agent_present: (A,) bool or None; edges and view as in
    `draw_frame` (the default view is the whole canvas, so a live picture does not jump).
    """
    cur = np.asarray(agent_pos, dtype=np.float64)
    if cur.ndim != 2 or cur.shape[1] != 2:
        raise LfgError("agent_pos", f"expected shape (A, 2), got {cur.shape}")
    if agent_trail is None:
        hist = cur[None]
    else:
        past = np.asarray(agent_trail, dtype=np.float64)
        if past.ndim != 3 or past.shape[1:] != cur.shape:
            raise LfgError("agent_trail", f"expected shape (K, {len(cur)}, 2), got {past.shape}")
        hist = np.concatenate([past, cur[None]], axis=0)
    return draw_frame(
        hist,
        len(hist) - 1,
        goal_pos,
        goal_alive,
        is_robot,
        agent_present=agent_present,
        canvas=canvas,
        size=size,
        trail=agent_trail is not None,
        edges=edges,
        labels=labels,
        view=view,
    )
