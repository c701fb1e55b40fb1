"""Draw one game state as an RGB image (NumPy + Pillow), in the style of the paper's figures.

Goals are green circles (captured goals faint), humans orange triangles and robots black
triangles pointing along their recent heading, with dashed trails of past positions and
small labels: agents are numbered from 1 and goals are g1..gM, as in the paper's Fig. 2/9.
Optional leader-follower edges are arrows from a follower to its leader, thicker and more
opaque the higher the leadership score, with the score printed next to them.

Coordinates: the game plane is `canvas` x `canvas` units with y pointing up; images have y
pointing down, so y is flipped (a position (x, y) lands at pixel column x * size / canvas,
row (canvas - y) * size / canvas).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from lfg.errors import LfgError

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
TEXT = (40, 40, 40)
# A captured goal keeps this fraction of its colour (the rest is background).
CAPTURED_ALPHA = 0.22
# Supersampling factor: drawing at 2x then downsampling gives smooth edges (Pillow's
# primitives are not antialiased) while shape interiors keep their exact colour.
SUPERSAMPLE = 2
# Heading = displacement over this many past steps (falls back to older motion if none).
HEADING_LOOKBACK = 5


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
) -> np.ndarray:
    """Render the game state at step `t` as an (size, size, 3) uint8 RGB image.

    agent_pos_T: (T, A, 2) positions of every agent over time (only steps <= t are used).
    goal_pos: (M, 2); goal_alive: (M,) bool at step t (captured goals are drawn faint).
    is_robot: (A,) bool (robots black, humans orange).
    agent_present: (A,) bool at step t, or (T, A) bool over time (trails then skip absences),
        or None (everyone present). Absent agents are not drawn.
    trail: True for the full dashed trail up to t, an int K for the last K steps, False none.
    edges: optional (follower, leader_column, weight) arrows; columns are agents 0..A-1 then
        goals A..A+M-1; width and opacity grow with the weight (clipped to [0, 1]).
    labels: draw agent numbers (from 1) and goal names g1..gM.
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

    ss = SUPERSAMPLE
    big = size * ss
    unit = big / 500.0  # sizes below are in pixels of a 500 px image
    k = big / canvas

    def px(xy: np.ndarray) -> np.ndarray:
        """Plane (..., 2) y-up -> supersampled pixel (..., 2) y-down."""
        xy = np.asarray(xy, dtype=np.float64)
        return np.stack([xy[..., 0] * k, (canvas - xy[..., 1]) * k], axis=-1)

    img = Image.new("RGB", (big, big), BACKGROUND)
    draw = ImageDraw.Draw(img)
    r_goal = 11 * unit
    r_agent = 12 * unit
    font = _font(max(8, int(round(12 * unit))))
    small_font = _font(max(7, int(round(10 * unit))))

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

    now = present[t]
    agent_px = px(pos[t])

    if edge_list:
        # Arrows go on a transparent layer so their opacity can encode the score.
        layer = Image.new("RGBA", (big, big), (0, 0, 0, 0))
        ldraw = ImageDraw.Draw(layer)
        texts = []
        for f, lead, w in edge_list:
            if not now[f] or (lead < n_agents and not now[lead]):
                continue  # an absent agent has no arrow
            w = float(np.clip(w, 0.0, 1.0))
            p0 = agent_px[f]
            p1 = agent_px[lead] if lead < n_agents else goal_px[lead - n_agents]
            d = p1 - p0
            dist = float(np.hypot(*d))
            end_gap = (r_agent if lead < n_agents else r_goal) + 2 * unit
            if dist <= r_agent + end_gap + 2 * unit:
                continue  # touching: no room for an arrow
            u = d / dist
            n = np.array([-u[1], u[0]])
            width = (1.0 + 3.5 * w) * unit
            head_len = 6 * unit + 2.5 * width
            head_w = 3 * unit + 1.8 * width
            a0 = p0 + u * (r_agent + 1 * unit)
            tip = p1 - u * end_gap
            base = tip - u * head_len
            alpha = int(round(255 * (0.3 + 0.7 * w)))
            col = (*ARROW, alpha)
            ldraw.line([tuple(a0), tuple(base)], fill=col, width=max(1, int(round(width))))
            ldraw.polygon(
                [tuple(tip), tuple(base + n * head_w), tuple(base - n * head_w)], fill=col
            )
            mid = (a0 + base) / 2 + n * (6 * unit + width)
            texts.append((mid, f"{w:.2f}", alpha))
        for mid, s, alpha in texts:
            ldraw.text(tuple(mid), s, fill=(*ARROW, max(alpha, 200)), font=small_font, anchor="mm")
        img.paste(layer, (0, 0), layer)
        draw = ImageDraw.Draw(img)

    heads = _headings(pos, present, t)
    for a in range(n_agents):
        if not now[a]:
            continue
        c = agent_px[a]
        h = np.array([heads[a, 0], -heads[a, 1]])  # y-up heading -> y-down pixels
        n = np.array([-h[1], h[0]])
        tri = [c + h * r_agent, c - h * 0.6 * r_agent + n * 0.75 * r_agent]
        tri.append(c - h * 0.6 * r_agent - n * 0.75 * r_agent)
        fill, edge = (ROBOT_FILL, ROBOT_EDGE) if robot[a] else (HUMAN_FILL, HUMAN_EDGE)
        draw.polygon(
            [tuple(p) for p in tri], fill=fill, outline=edge, width=max(1, int(round(unit)))
        )

    if labels:
        off = np.array([1.0, -1.0]) * (r_agent * 0.9)
        items = [(goal_px[m] + off, f"g{m + 1}") for m in range(n_goals)]
        items += [(agent_px[a] + off, str(a + 1)) for a in range(n_agents) if now[a]]
        placed: list[tuple[float, float, float]] = []  # (x_left, x_right, y) of drawn labels
        for at, text in items:
            x, y = float(at[0]), float(at[1])
            w = draw.textlength(text, font=font)
            # Entities on top of each other (agents on a goal): put the labels side by side.
            for x0, x1, y0 in placed:
                if abs(y - y0) < 10 * unit and x < x1 + 2 * unit and x + w > x0 - 2 * unit:
                    x = x1 + 4 * unit
            placed.append((x, x + w, y))
            draw.text((x, y), text, fill=TEXT, font=font, anchor="ls")

    img = img.resize((size, size), Image.Resampling.BOX)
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
) -> np.ndarray:
    """One live game state as an (size, size, 3) uint8 image (for an env's "rgb_array").

    agent_pos: (A, 2) current positions; agent_trail: (K, A, 2) past positions, oldest first
    (None: no trail; the heading then points up). goal_pos: (M, 2); goal_alive: (M,) bool;
    is_robot: (A,) bool; agent_present: (A,) bool or None; edges as in `draw_frame`.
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
    )
