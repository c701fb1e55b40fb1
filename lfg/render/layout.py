"""Picture layout: the plane rectangle a frame shows, and greedy placement of label boxes.

A view is (x0, y0, x1, y1) in plane units (y up). Boxes are (left, top, right, bottom) in
image pixels (y down).
"""

from __future__ import annotations

import math

import numpy as np

from lfg.errors import LfgError

View = tuple[float, float, float, float]

# Views wider (or taller) than this are padded along their short side: a 30:1 corridor as a
# 30:1 image would be a few pixels high.
MAX_ASPECT = 4.0
# A view's long side is at least this fraction of the canvas, or this many neighbour
# spacings if that is less, so one agent standing still is not blown up to fill the picture
# while a tight group (units of body lengths) still is zoomed in on.
MIN_VIEW_FRACTION = 0.2
MIN_VIEW_SPACINGS = 10.0
# Frames sampled to measure a game's neighbour spacing.
SPACING_FRAMES = 20
# Border around the agents' box: a fraction of its long side plus room (in pixels of a
# 500 px picture) for a glyph and its label.
MARGIN_FRACTION = 0.04
MARGIN_PX = 34.0


def check_view(view: View) -> View:
    """`view` as four floats with x1 > x0 and y1 > y0 (LfgError("view") otherwise)."""
    try:
        x0, y0, x1, y1 = (float(v) for v in view)
    except (TypeError, ValueError):
        raise LfgError("view", f"expected (x0, y0, x1, y1), got {view!r}") from None
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or not (x1 > x0 and y1 > y0):
        raise LfgError("view", f"need finite x1 > x0 and y1 > y0, got {view!r}")
    return x0, y0, x1, y1


def clamp_aspect(view: View, max_aspect: float = MAX_ASPECT) -> View:
    """`view` grown about its centre along the short side so that w / h is in [1/r, r]."""
    x0, y0, x1, y1 = view
    w, h = x1 - x0, y1 - y0
    if w > max_aspect * h:
        grow = (w / max_aspect - h) / 2
        return x0, y0 - grow, x1, y1 + grow
    if h > max_aspect * w:
        grow = (h / max_aspect - w) / 2
        return x0 - grow, y0, x1 + grow, y1
    return view


def image_shape(view: View, size: int) -> tuple[int, int]:
    """(height, width) in pixels of a picture of `view` with about size * size pixels.

    The view's aspect ratio is kept; a square view gives exactly (size, size).
    """
    x0, y0, x1, y1 = view
    aspect = (x1 - x0) / (y1 - y0)
    return max(16, round(size / math.sqrt(aspect))), max(16, round(size * math.sqrt(aspect)))


def median_spacing(pos: np.ndarray, present: np.ndarray) -> float | None:
    """Median distance from a present agent to its nearest present neighbour.

    pos: (T, A, 2); present: (T, A) bool. Measured on up to 20 evenly spaced steps; None
    if no sampled step has two agents.
    """
    pos = np.asarray(pos, dtype=np.float64)
    present = np.asarray(present, dtype=bool) & np.isfinite(pos).all(axis=-1)
    steps = np.flatnonzero(present.sum(axis=1) >= 2)
    if steps.size == 0:
        return None
    steps = steps[np.linspace(0, steps.size - 1, min(SPACING_FRAMES, steps.size)).astype(int)]
    near = []
    for t in steps:
        q = pos[t][present[t]]
        d = np.hypot(*(q[:, None] - q[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        near.append(d.min(axis=1))
    return float(np.median(np.concatenate(near)))


def agents_view(
    pos: np.ndarray,
    present: np.ndarray,
    canvas: float,
    max_aspect: float = MAX_ASPECT,
) -> View | None:
    """The rectangle around every present position, with a margin; None if nobody is present.

    pos: (T, A, 2) plane positions (or (A, 2): one step); present: (T, A) (or (A,)) bool.
    The result has aspect ratio in
    [1/max_aspect, max_aspect] and a long side >= min(20% of `canvas`, 10 neighbour
    spacings).
    """
    pos = np.asarray(pos, dtype=np.float64)
    present = np.asarray(present, dtype=bool)
    if pos.ndim == 2:
        pos, present = pos[None], present[None]
    pts = pos[present]
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return None
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, ext = (lo + hi) / 2, hi - lo
    min_side = MIN_VIEW_FRACTION * canvas
    spacing = median_spacing(pos, present)
    if spacing is not None and spacing > 0:
        min_side = min(min_side, MIN_VIEW_SPACINGS * spacing)
    if ext.max() < min_side:
        ext = np.maximum(ext, min_side)  # a small group gets a square of the minimum size
    half = ext / 2 + MARGIN_FRACTION * ext.max()

    def box(half: np.ndarray) -> View:
        return mid[0] - half[0], mid[1] - half[1], mid[0] + half[0], mid[1] + half[1]

    # The pixel margin in plane units, for the final (aspect-clamped) view: a picture of
    # about size^2 pixels shows sqrt(w * h) plane units per `size` pixels, whatever `size`.
    x0, y0, x1, y1 = clamp_aspect(box(half), max_aspect)
    pad = MARGIN_PX / 500.0 * math.sqrt((x1 - x0) * (y1 - y0))
    return clamp_aspect(box(half + pad), max_aspect)


def _overlap(box: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Intersection areas of boxes (K, 4) with boxes (O, 4): (K, O)."""
    w = np.minimum(box[:, None, 2], others[None, :, 2]) - np.maximum(
        box[:, None, 0], others[None, :, 0]
    )
    h = np.minimum(box[:, None, 3], others[None, :, 3]) - np.maximum(
        box[:, None, 1], others[None, :, 1]
    )
    return np.clip(w, 0, None) * np.clip(h, 0, None)


def label_candidates(center: np.ndarray, wh: np.ndarray, radius: float) -> np.ndarray:
    """(K, 2) top-left corners of a (w, h) label around a glyph of `radius` at `center`.

    Nearest first: the 8 compass points just outside the glyph, then two rings farther out.
    """
    w, h = float(wh[0]), float(wh[1])
    out = []
    for ring in (1.0, 2.2, 3.6):
        d = radius * ring
        # Upper right first: the paper's figures label agents there.
        for dx, dy in ((1, -1), (1, 0), (-1, -1), (1, 1), (-1, 1), (-1, 0), (0, -1), (0, 1)):
            x = center[0] + dx * d + (0 if dx > 0 else -w if dx < 0 else -w / 2)
            y = center[1] + dy * d + (0 if dy > 0 else -h if dy < 0 else -h / 2)
            out.append((x, y))
    return np.asarray(out, dtype=np.float64)


def place_labels(
    candidates: list[np.ndarray],
    wh: np.ndarray,
    obstacles: np.ndarray,
    bounds: tuple[float, float, float, float],
) -> np.ndarray:
    """Greedy label boxes, in order: each takes its first candidate that hits nothing.

    candidates: per label a (K_i, 2) array of top-left corners, preferred first.
    wh: (N, 2) label widths and heights. obstacles: (O, 4) boxes labels should avoid
    (glyphs, the legend). bounds: the picture's box. Returns (N, 4) boxes. A label never
    overlaps an earlier one if any candidate allows it, and stays inside `bounds` if it
    can; among those candidates it takes the one covering the least obstacle area.
    """
    obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 4)
    bx0, by0, bx1, by1 = bounds
    placed = np.zeros((0, 4))
    out = np.zeros((len(candidates), 4))
    for i, (cand, (w, h)) in enumerate(zip(candidates, wh, strict=True)):
        boxes = np.column_stack([cand[:, 0], cand[:, 1], cand[:, 0] + w, cand[:, 1] + h])
        # Areas below this are rounding noise: a box exactly touching another is clear.
        eps = 1e-6 * w * h
        inside = np.clip(np.minimum(boxes[:, 2], bx1) - np.maximum(boxes[:, 0], bx0), 0, None)
        inside *= np.clip(np.minimum(boxes[:, 3], by1) - np.maximum(boxes[:, 1], by0), 0, None)
        cut = w * h - inside
        hit = _overlap(boxes, obstacles).sum(axis=1) if len(obstacles) else np.zeros(len(boxes))
        clash = _overlap(boxes, placed).sum(axis=1) if len(placed) else np.zeros(len(boxes))
        # Tiers: clear of other labels and inside the picture, then clear of other labels,
        # then anything; within a tier the least covered glyph area, earliest candidate.
        tier = np.where(clash > eps, 2, np.where(cut > eps, 1, 0))
        cost = hit + 10.0 * cut + 100.0 * clash
        cost[cost <= eps] = 0.0
        best = tier == tier.min()
        k = int(np.flatnonzero(best)[np.argmin(cost[best])])
        out[i] = boxes[k]
        placed = np.vstack([placed, boxes[k]])
    return out
