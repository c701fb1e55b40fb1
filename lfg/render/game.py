"""Render recorded games from a `Dataset` to files: GIF animations, PNG stills, contact sheets.

Files are written atomically (a temporary file in the target directory, then `os.replace`),
so an error never leaves a partial image behind.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from lfg.data.dataset import Dataset
from lfg.errors import LfgError
from lfg.fileio import atomic_output
from lfg.render.draw import TEXT, Edge, _font, draw_frame, frame_geometry, pick_legend_corner
from lfg.render.layout import MAX_ASPECT, View, agents_view, check_view, median_spacing

# A GIF shows at most about this many frames unless `stride` is given (a 1000-step game is
# every 10th step: ~100 frames, a few hundred kB to a few MB at 500 px).
MAX_GIF_FRAMES = 100
# The last GIF frame is held this long so the outcome can be seen before the loop restarts.
HOLD_LAST_MS = 2000
# Glyphs (24 px across in a 500 px picture) shrink when neighbours are closer than this many
# pixels, down to MIN_GLYPH_SCALE, so that a dense group does not become one blob.
CROWD_SPACING_PX = 30.0
MIN_GLYPH_SCALE = 0.4


def _check_out(out_path: str | Path, allowed: Sequence[str]) -> Path:
    """Validate the output path's extension and directory; return it as a Path."""
    out = Path(out_path)
    ext = out.suffix.lower()
    if ext not in allowed:
        raise LfgError(
            "out", f"unsupported extension {ext or '(none)'!r}; allowed {', '.join(allowed)}"
        )
    if not out.parent.is_dir():
        raise LfgError("out", f"directory {str(out.parent)!r} does not exist")
    return out


def _check_game(dataset: Dataset, game: int) -> int:
    """Validate a game index against the dataset; return it as an int."""
    try:
        g = int(game)
    except (TypeError, ValueError):
        g = -1
    if g != game or not 0 <= g < dataset.n_games:
        raise LfgError("game", f"index {game} out of range; allowed 0..{dataset.n_games - 1}")
    return g


def _canvas(dataset: Dataset) -> float:
    """The dataset's plane size (500 unless its metadata says otherwise)."""
    meta = dataset.meta if isinstance(dataset.meta, dict) else {}
    return float(meta.get("canvas", 500.0))


def game_view(
    dataset: Dataset, g: int, view: str | View = "agents", max_aspect: float = MAX_ASPECT
) -> View | None:
    """The plane rectangle the frames of game `g` show (None: the whole canvas).

    view: "agents" for the box around every present agent over the whole game (so that
    the view does not jump between frames) with a margin, aspect ratio within
    [1/max_aspect, max_aspect]; "canvas" for the whole canvas; or an (x0, y0, x1, y1).
    """
    if isinstance(view, str):
        if view == "canvas":
            return None
        if view != "agents":
            raise LfgError("view", f"got {view!r}; allowed 'agents', 'canvas' or (x0, y0, x1, y1)")
        length = int(dataset.length[g])
        return agents_view(
            dataset.agent_pos[g, :length],
            dataset.agent_present[g, :length],
            _canvas(dataset),
            max_aspect,
        )
    return check_view(view)


def crowd_glyph_scale(dataset: Dataset, g: int, view: View | None, size: int) -> float:
    """`draw_frame`'s glyph_scale for game `g`: 1, or less where neighbours are close.

    The game's median neighbour spacing in pixels of a 500 px picture, over 30
    (`CROWD_SPACING_PX`), clipped to [0.4, 1].
    """
    length = int(dataset.length[g])
    spacing = median_spacing(dataset.agent_pos[g, :length], dataset.agent_present[g, :length])
    if spacing is None:
        return 1.0
    geom = frame_geometry(view, _canvas(dataset), size)
    px500 = spacing * geom.scale / geom.unit
    return float(np.clip(px500 / CROWD_SPACING_PX, MIN_GLYPH_SCALE, 1.0))


def _game_legend_corner(dataset: Dataset, g: int, view: View | None, size: int, edges: bool) -> str:
    """The legend corner covering the fewest agent positions of the whole game."""
    length = int(dataset.length[g])
    seen = dataset.agent_pos[g, :length][dataset.agent_present[g, :length]]
    geom = frame_geometry(view, _canvas(dataset), size)
    return pick_legend_corner(
        geom, seen, edges, dataset.n_goals, bool(np.asarray(dataset.is_robot).any())
    )


def _game_frame(
    dataset: Dataset,
    g: int,
    t: int,
    size: int,
    edges: Sequence[Edge] | None,
    labels: bool = True,
    *,
    view: View | None = None,
    legend: bool = False,
    legend_corner: str | None = None,
    edge_scores: bool = False,
    glyph_scale: float = 1.0,
) -> np.ndarray:
    """(H, W, 3) uint8 image of game `g` at step `t` with trails up to t (see `draw_frame`)."""
    canvas = _canvas(dataset)
    return draw_frame(
        dataset.agent_pos[g, : t + 1],
        t,
        dataset.goal_pos[g],
        dataset.goal_alive[g, t],
        dataset.is_robot,
        agent_present=dataset.agent_present[g, : t + 1],
        canvas=canvas,
        size=size,
        trail=True,
        edges=edges,
        labels=labels,
        view=view,
        legend=legend,
        legend_corner=legend_corner,
        edge_scores=edge_scores,
        glyph_scale=glyph_scale,
    )


def frame_steps(length: int, stride: int | None = None) -> list[int]:
    """The steps a GIF of a `length`-step game shows: every `stride`-th, always the last.

    stride None: chosen so that there are at most `MAX_GIF_FRAMES` frames.
    """
    if stride is None:
        stride = max(1, math.ceil(length / MAX_GIF_FRAMES))
    if stride < 1:
        raise LfgError("stride", f"stride must be >= 1, got {stride}")
    steps = list(range(0, length, stride))
    if steps[-1] != length - 1:
        steps.append(length - 1)
    return steps


def render_game(
    dataset: Dataset,
    game: int,
    out_path: str | Path,
    fps: float = 30,
    stride: int | None = None,
    size: int = 500,
    edges_fn: Callable[[int], Sequence[Edge] | None] | None = None,
    *,
    view: str | View = "agents",
    legend: bool | None = None,
    edge_scores: bool = False,
    glyph_scale: float | None = None,
) -> Path:
    """Write game `game` of `dataset` to `out_path`; return the path.

    `.gif`: an animation of every `stride`-th step (None: at most ~100 frames) at `fps`
        frames per second, the last step always included and held for 2 s.
    `.png`: the final step with full trails.
    edges_fn(t) -> edges: optional leader-follower arrows for step t (see `draw_frame`).
    view: "agents" (zoom to the agents over the whole game), "canvas" or (x0, y0, x1, y1),
        see `game_view`; frames have about size^2 pixels in the view's aspect ratio.
    legend: draw the legend in the corner that covers the fewest agent positions of the
        game; None: when `edges_fn` is given. edge_scores: print arrow weights.
    glyph_scale: size factor of agents and arrows; None: `crowd_glyph_scale`.
    Raises LfgError("out") for other extensions, LfgError("game") for a bad index.
    """
    out = _check_out(out_path, (".gif", ".png"))
    g = _check_game(dataset, game)
    if not fps > 0:
        raise LfgError("fps", f"fps must be > 0, got {fps}")
    length = int(dataset.length[g])
    v = game_view(dataset, g, view)
    show_legend = edges_fn is not None if legend is None else bool(legend)
    corner = _game_legend_corner(dataset, g, v, size, edges_fn is not None) if show_legend else None
    scale = crowd_glyph_scale(dataset, g, v, size) if glyph_scale is None else glyph_scale

    def edges_at(t: int) -> Sequence[Edge] | None:
        if edges_fn is None:
            return None
        # [] rather than None keeps the legend and initiator rings the same in every frame.
        return edges_fn(t) or []

    def frame(t: int) -> np.ndarray:
        return _game_frame(
            dataset,
            g,
            t,
            size,
            edges_at(t),
            view=v,
            legend=show_legend,
            legend_corner=corner,
            edge_scores=edge_scores,
            glyph_scale=scale,
        )

    if out.suffix.lower() == ".png":
        img = frame(length - 1)
        with atomic_output(out) as tmp:
            Image.fromarray(img).save(tmp, format="PNG", optimize=True)
        return out

    steps = frame_steps(length, stride)
    frames = [frame(t) for t in steps]
    # One shared palette, built from the first and last frames (they hold every colour used:
    # live goals at the start, the longest trails at the end), keeps colours stable across
    # frames and the file small.
    probe = Image.fromarray(np.concatenate([frames[0], frames[-1]], axis=1))
    palette = probe.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    pal_frames = [
        Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames
    ]
    ms = max(20, int(round(1000 / fps)))
    durations = [ms] * (len(pal_frames) - 1) + [max(ms, HOLD_LAST_MS)]
    with atomic_output(out) as tmp:
        pal_frames[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=pal_frames[1:],
            duration=durations,
            loop=0,
            optimize=False,
        )
    return out


def render_grid(
    dataset: Dataset,
    out_path: str | Path,
    games: Sequence[int] | None = None,
    cols: int = 4,
    size: int = 250,
    edges_fn: Callable[[int, int], Sequence[Edge] | None] | None = None,
    *,
    view: str = "agents",
    legend: bool = False,
) -> Path:
    """Write a PNG contact sheet of the final steps of several games; return the path.

    games: game indices (None: the first 16). cols: tiles per row; size: tile side in px.
    edges_fn(game, t) -> edges: optional arrows per tile. Each tile is captioned with the
    game's `game_id`. view: "agents" (each tile zoomed to its game's agents, kept square)
    or "canvas". legend: a legend in every tile (off: tiles are small).
    """
    out = _check_out(out_path, (".png",))
    idx = list(range(min(dataset.n_games, 16))) if games is None else list(games)
    if not idx:
        raise LfgError("games", "no games to draw")
    idx = [_check_game(dataset, g) for g in idx]
    if cols < 1:
        raise LfgError("cols", f"cols must be >= 1, got {cols}")
    cols = min(cols, len(idx))
    rows = math.ceil(len(idx) / cols)
    pad = 4
    sheet = Image.new(
        "RGB", (cols * (size + pad) + pad, rows * (size + pad) + pad), (200, 200, 200)
    )
    font = _font(max(8, size // 20))
    for i, g in enumerate(idx):
        t = int(dataset.length[g]) - 1
        edges = edges_fn(g, t) if edges_fn is not None else None
        v = game_view(dataset, g, view, max_aspect=1.0)
        scale = crowd_glyph_scale(dataset, g, v, size)
        tile = _game_frame(dataset, g, t, size, edges, view=v, legend=legend, glyph_scale=scale)
        tile = Image.fromarray(tile)
        ImageDraw.Draw(tile).text(
            (4, 4), f"game {int(dataset.game_id[g])}", fill=TEXT, font=font, anchor="la"
        )
        r, c = divmod(i, cols)
        sheet.paste(tile, (pad + c * (size + pad), pad + r * (size + pad)))
    with atomic_output(out) as tmp:
        sheet.save(tmp, format="PNG", optimize=True)
    return out
