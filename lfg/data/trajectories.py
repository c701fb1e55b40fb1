"""Import any team's recorded motion (a table of `agent, t, x, y` rows) as a `Dataset`.

Input: a CSV (header line first; `,`, tab or `;` separated) or Parquet file with one row
per observation: agent id, time, position. Column names are settings (`agent_col`, ...).
`t` is seconds, or a frame number when `fps` is given. Rows may come in any order as long
as each agent's rows go forward in time; an (agent, t) pair may appear once.

Normalisation (docs/import.md), each step overridable:
- Space: `u = scale * x + offset[0]`, `v = scale * y + offset[1]` (one scale, aspect kept).
  By default (`fit`) the bounding box of all tracks is fitted inside the `canvas` plane
  minus `margin` and centred; `scale=` fixes the scale (still centred); `fit=False` keeps
  the input frame (offset 0, scale 1 unless `scale=`).
- Time: the paper's humans move 1 unit per step, so one step lasts
  `step_seconds = 1 / (speed * scale)`, where `speed` (input distance units per second)
  defaults to the median speed of moving agents: the duration-weighted median over
  segments between consecutive observations of one agent, ignoring segments slower than
  `MOVING_FRACTION` of the 95th-percentile segment speed (standing, tracking jitter).
  Positions are interpolated linearly onto the grid `t0 + k * step_seconds`.
- Presence: an agent is present from its first to its last observation, except inside a
  hole between two observations more than `max_gap` seconds apart (default
  `GAP_SAMPLES` times the median sampling interval, i.e. up to two missed samples are
  interpolated). Outside presence the position is held at the nearest present one.
- Games: one per file, or consecutive `window`-second games; each holds the agents present
  in it, in order of appearance (then id), padded with never-present slots at the plane
  centre. `max_agents` keeps, per game, the agents present for the most steps.
- Goals: "none" (0 goals), "exits" (one per side of the tracks' box people leave through,
  as `lfg.data.eth_ucy`) or a CSV/Parquet file with columns `x, y` and optionally `goal`
  (ids), in input units, mapped like the tracks. Goals are never captured.
- Labels: none; `leader` and `action` are -1, `is_robot` all False.

Metadata keys (plain JSON values; game g, agent column a, step k):
    source "trajectories"; input (file name); columns {"agent", "t", "x", "y": file column};
    n_rows (observations read);
    fps (None: t is seconds); t_unit ("s" or "frame");
    t0 (input t of global step 0); dt (input t per step, = step_seconds * fps or
    step_seconds); step_seconds; n_steps (global grid steps); window (seconds or None);
    window_steps (steps per game window); game_t0[g] (input t of step 0 of game g; game g
    covers global steps game_id[g] * window_steps + k);
    agent_ids[g][a] (input agent id, int or str; None for padding);
    scale (units per input distance unit); offset [u0, v0]; fit; canvas; margin;
    speed (input units/s that maps to 1 unit/step); median_speed (measured, None if nobody
    moves); max_gap_seconds; sample_seconds (median sampling interval);
    max_agents; goal_source ("none", "exits" or "file"); goal_ids (file ids or None);
    median_spacing (median nearest-neighbour distance in plane units, None if no two
    agents are ever present at once; below the bodies' contact distance the import warns).
Inverse maps: `x = (u - offset[0]) / scale`; input t of (g, k) is `game_t0[g] + k * dt`;
`locate` maps input (agent, t) rows to (game, step, column).
"""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from lfg.data.dataset import Dataset
from lfg.data.eth_ucy import (
    exit_goals,
    fill_games,
    recording_dataset,
    resample_track,
    window_games,
)
from lfg.data.frame import nearest_distances
from lfg.errors import LfgError
from lfg.game.config import GameConfig

ROLES = ("agent", "t", "x", "y")
PARQUET_SUFFIXES = (".parquet", ".pq")
# Segments slower than this fraction of the 95th-percentile segment speed count as standing.
MOVING_FRACTION = 0.1
# Holes of up to this many sampling intervals (two missed samples) are interpolated.
GAP_SAMPLES = 3.0
# Refuse grids longer than this many steps, or games bigger than this many agent-steps
# (~0.8 GB of positions): the user should pass a window or a longer step.
MAX_STEPS = 10_000_000
MAX_CELLS = 100_000_000


@dataclass(frozen=True)
class TrajectoryImport:
    """Settings of `import_trajectories` (see the module docstring for the rules).

    agent_col, t_col, x_col, y_col: the file's column names of the four roles.
    fps: frames per second when t is a frame number; None: t is seconds.
    goals: "none" (0 goals), "exits" (estimated), or the path of a goals file.
    window: cut into games of this many seconds; None: one game.
    max_agents: at most this many agents per game (those present for the most steps).
    step_seconds: duration of one step; None: `1 / (speed * scale)`.
    speed: input distance units per second mapped to 1 unit per step; None: the median
        speed of moving agents.
    scale: plane units per input distance unit; None: fitted (or 1 without `fit`).
    fit: centre (and, without `scale`, fit) the tracks in the canvas; False: offset 0.
    max_gap: longest hole in a track (seconds) still interpolated; None: 3 sampling intervals.
    canvas, margin: plane size and the border (units) left around the tracks when fitting.
    delimiter: CSV field separator; None: the most frequent of `,` tab `;` in the header.
    """

    agent_col: str = "agent"
    t_col: str = "t"
    x_col: str = "x"
    y_col: str = "y"
    fps: float | None = None
    goals: str | Path = "none"
    window: float | None = None
    max_agents: int | None = None
    step_seconds: float | None = None
    speed: float | None = None
    scale: float | None = None
    fit: bool = True
    max_gap: float | None = None
    canvas: float = 500.0
    margin: float = 25.0
    delimiter: str | None = None

    def columns(self) -> dict[str, str]:
        """Role -> file column name."""
        return {"agent": self.agent_col, "t": self.t_col, "x": self.x_col, "y": self.y_col}

    def check(self) -> None:
        """Raise `LfgError` naming the first bad setting."""
        positive = {
            "fps": self.fps,
            "window": self.window,
            "step_seconds": self.step_seconds,
            "speed": self.speed,
            "scale": self.scale,
            "max_gap": self.max_gap,
        }
        for name, v in positive.items():
            if v is not None and not (math.isfinite(v) and v > 0):
                raise LfgError(name, f"must be a positive number, got {v}")
        if self.max_agents is not None and self.max_agents < 1:
            raise LfgError("max_agents", f"must be >= 1, got {self.max_agents}")
        if not self.canvas > 0 or not 0 <= self.margin < self.canvas / 2:
            raise LfgError(
                "margin",
                f"need canvas > 0 and 0 <= margin < canvas / 2, got {self.canvas}, {self.margin}",
            )
        names = list(self.columns().values())
        if any(not n for n in names) or len(set(names)) != len(names):
            raise LfgError("columns", f"need four distinct non-empty column names, got {names}")


def parse_columns(spec: str) -> dict[str, str]:
    """`"agent=id,t=frame"` -> settings `{"agent_col": "id", "t_col": "frame"}`."""
    out: dict[str, str] = {}
    for item in (s.strip() for s in spec.split(",")):
        if not item:
            continue
        role, sep, name = (s.strip() for s in item.partition("="))
        if not sep or role not in ROLES or not name:
            raise LfgError(
                "columns",
                f"bad item {item!r}; expected ROLE=COLUMN with ROLE one of {', '.join(ROLES)}",
            )
        out[f"{role}_col"] = name
    return out


# --- reading -------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Table:
    """The named columns of an input file as strings or arrays, with row labels."""

    values: dict[str, Any]  # role -> list[str] (CSV) or np.ndarray (Parquet)
    where: list[str]  # per row "line N" (CSV) or "row N" (Parquet), for messages
    n_rows: int


def _missing(name: str, have: list[str], path: Path) -> LfgError:
    return LfgError(name, f"missing column; {path.name} has columns {', '.join(have) or '(none)'}")


def _read_csv(
    path: Path, names: dict[str, str], delimiter: str | None, optional: frozenset[str]
) -> _Table:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise LfgError("trajectories", f"cannot read {path}: {e}") from None
    lines = text.splitlines()
    header_no = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if header_no is None:
        raise LfgError("trajectories", f"{path}: empty file (expected a header line)")
    if delimiter is None:
        header = lines[header_no]
        counts = {d: header.count(d) for d in (",", "\t", ";")}
        delimiter = max(counts, key=lambda d: counts[d]) if max(counts.values()) else ","
    reader = csv.reader(lines[header_no:], delimiter=delimiter)
    head = [h.strip() for h in next(reader)]
    for role, name in names.items():
        if name not in head and role not in optional:
            raise _missing(name, head, path)
    names = {role: name for role, name in names.items() if name in head}
    if len(set(head)) != len(head):
        dup = sorted({h for h in head if head.count(h) > 1})
        raise LfgError(dup[0], f"{path.name} line {header_no + 1}: column named twice")
    idx = {role: head.index(name) for role, name in names.items()}
    values: dict[str, list[str]] = {role: [] for role in names}
    where = []
    for row in reader:
        lineno = header_no + reader.line_num
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(head):
            raise LfgError(
                "trajectories",
                f"{path.name} line {lineno}: expected {len(head)} fields "
                f"({delimiter!r}-separated), got {len(row)}",
            )
        for role, i in idx.items():
            values[role].append(row[i].strip())
        where.append(f"line {lineno}")
    return _Table(values, where, len(where))


def _read_parquet(path: Path, names: dict[str, str], optional: frozenset[str]) -> _Table:
    import pyarrow.parquet as pq

    try:
        have = pq.read_schema(path).names
    except Exception as e:  # pyarrow raises several types for non-Parquet files
        raise LfgError("trajectories", f"{path} is not a readable Parquet file ({e})") from None
    for role, name in names.items():
        if name not in have and role not in optional:
            raise _missing(name, list(have), path)
    names = {role: name for role, name in names.items() if name in have}
    try:
        table = pq.read_table(path, columns=list(names.values()))
    except Exception as e:
        raise LfgError("trajectories", f"{path}: unreadable ({e})") from None
    values = {}
    for role, name in names.items():
        col = table.column(name)
        if col.null_count:
            first = int(np.flatnonzero(np.asarray(col.is_null()))[0])
            raise LfgError(name, f"row {first + 1}: empty value")
        values[role] = np.asarray(col.to_numpy(zero_copy_only=False))
    return _Table(values, [f"row {i + 1}" for i in range(table.num_rows)], table.num_rows)


def _read(
    path: Path,
    names: dict[str, str],
    delimiter: str | None,
    optional: frozenset[str] = frozenset(),
    field: str = "trajectories",
) -> _Table:
    """The columns `names` (role -> column) of a CSV or Parquet file; `optional` may lack."""
    if not path.is_file():
        raise LfgError(field, f"{path} not found")
    if path.suffix.lower() in PARQUET_SUFFIXES:
        return _read_parquet(path, names, optional)
    return _read_csv(path, names, delimiter, optional)


def _show(v: Any) -> str:
    """A value as the user wrote it, quoted (no NumPy type names)."""
    return repr(str(v) if isinstance(v, str) else v.item() if isinstance(v, np.generic) else v)


def _numbers(vals: Any, name: str, where: list[str]) -> np.ndarray:
    """(N,) float64 finite numbers of a column, or LfgError(name) naming the first bad row."""
    arr = np.asarray(vals)
    if arr.dtype.kind in "iufb":
        out = arr.astype(np.float64)
    else:
        out = np.empty(len(arr), np.float64)
        for i, v in enumerate(arr):
            try:
                out[i] = float(v)
            except (TypeError, ValueError):
                raise LfgError(
                    name, f"{where[i]}: could not parse {_show(v)} as a number"
                ) from None
    bad = np.flatnonzero(~np.isfinite(out))
    if bad.size:
        i = int(bad[0])
        raise LfgError(name, f"{where[i]}: {_show(arr[i])} is not a finite number")
    return out


def _ids(vals: Any, name: str, where: list[str]) -> list[int] | list[str]:
    """Agent ids as ints when every id is an integer (1, "7", 3.0), else as strings."""
    arr = np.asarray(vals)
    if arr.dtype.kind in "iub":
        return [int(v) for v in arr]
    if arr.dtype.kind == "f":
        if np.isfinite(arr).all() and (arr == np.round(arr)).all():
            return [int(v) for v in arr]
        return [repr(float(v)) for v in arr]
    strs = [str(v).strip() for v in arr]
    for i, s in enumerate(strs):
        if not s:
            raise LfgError(name, f"{where[i]}: empty agent id")
    try:
        floats = [float(s) for s in strs]
    except ValueError:
        return strs
    if all(math.isfinite(f) and f == round(f) for f in floats):
        return [int(f) for f in floats]
    return strs


# --- normalisation -------------------------------------------------------------------------


def _median_speed(
    times: list[np.ndarray], tracks: list[np.ndarray], max_gap: float
) -> float | None:
    """Duration-weighted median speed (input units/s) of moving segments; None: none move."""
    dts, speeds = [], []
    for tm, xy in zip(times, tracks, strict=True):
        dt = np.diff(tm)
        ok = dt <= max_gap
        dts.append(dt[ok])
        speeds.append(np.hypot(*np.diff(xy, axis=0)[ok].T) / dt[ok])
    dt, v = np.concatenate(dts), np.concatenate(speeds)
    if v.size == 0 or not (v > 0).any():
        return None
    moving = v >= MOVING_FRACTION * np.percentile(v, 95)
    dt, v = dt[moving], v[moving]
    order = np.argsort(v, kind="stable")
    cum = np.cumsum(dt[order])
    return float(v[order][np.searchsorted(cum, cum[-1] / 2)])


def _read_goals(path: Path) -> tuple[np.ndarray, list[Any]]:
    """(M, 2) goal positions (input units) and ids (column `goal`, else 0..M-1) of a file."""
    if not path.is_file():
        raise LfgError("goals", f"{path} not found (or pass 'none' or 'exits')")
    names = {"goal": "goal", "x": "x", "y": "y"}
    table = _read(path, names, None, optional=frozenset({"goal"}), field="goals")
    if table.n_rows == 0:
        raise LfgError("goals", f"{path}: no goals (use 'none' for no goals)")
    xy = np.stack([_numbers(table.values[r], r, table.where) for r in ("x", "y")], axis=1)
    if "goal" in table.values:
        ids = _ids(table.values["goal"], "goal", table.where)
    else:
        ids = list(range(table.n_rows))
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise LfgError("goal", f"{path.name}: goal {dup!r} listed twice")
    return xy, ids


@dataclass(frozen=True)
class Observations:
    """The rows of a trajectory file: agent ids (ints, or strings when any id is not an
    integer), t (input units), positions, and each row's label ("line 7", "row 7")."""

    agent: list[Any]
    t: np.ndarray
    xy: np.ndarray
    where: list[str]


def read_observations(path: str | Path, settings: TrajectoryImport | None = None) -> Observations:
    """Parse and check the rows of a trajectory file (columns and delimiter from `settings`).

    Raises LfgError naming the column and line of the first bad value, of a repeated
    (agent, t) or of an agent whose rows go back in time; or of an empty file.
    """
    s = settings or TrajectoryImport()
    path = Path(path)
    names = s.columns()
    table = _read(path, names, s.delimiter)
    if table.n_rows == 0:
        raise LfgError("trajectories", f"{path}: no rows after the header")
    where = table.where
    ids = _ids(table.values["agent"], names["agent"], where)
    t_in = _numbers(table.values["t"], names["t"], where)
    xy = np.stack([_numbers(table.values[r], names[r], where) for r in ("x", "y")], axis=1)
    last: dict[Any, int] = {}
    for j, a in enumerate(ids):
        i = last.get(a)
        if i is not None and t_in[j] <= t_in[i]:
            if t_in[j] == t_in[i]:
                msg = f"{where[j]}: agent {a!r} at t {t_in[j]:g} already on {where[i]}"
            else:
                msg = (
                    f"{where[j]}: agent {a!r} goes back in time (t {t_in[j]:g} after "
                    f"{t_in[i]:g} on {where[i]}); list each agent's rows in time order"
                )
            raise LfgError(names["t"], msg)
        last[a] = j
    return Observations(ids, t_in, xy, where)


def import_trajectories(
    path: str | Path, settings: TrajectoryImport | None = None, /, **overrides: Any
) -> Dataset:
    """Read a trajectory table into a `Dataset` (rules: the module docstring).

    settings: a `TrajectoryImport`; keyword overrides replace its fields (e.g. `fps=25`).
    Returns G games x T steps x A agents x M goals; raises LfgError naming the column and
    line (or setting) on bad input.
    """
    s = replace(settings or TrajectoryImport(), **overrides)
    s.check()
    path = Path(path)
    obs = read_observations(path, s)
    ids, t_in, xy = obs.agent, obs.t, obs.xy
    secs = t_in / s.fps if s.fps else t_in

    # --- tracks: rows grouped by agent (ids sorted), each in time order (checked above).
    uniq = sorted(set(ids))
    code = {a: i for i, a in enumerate(uniq)}
    agent_idx = np.array([code[a] for a in ids], dtype=np.int64)
    order = np.argsort(agent_idx, kind="stable")
    tracks_rows = np.split(order, np.flatnonzero(np.diff(agent_idx[order])) + 1)
    t0_in = float(t_in.min())
    t0 = float(secs.min())
    times = [secs[r] - t0 for r in tracks_rows]  # seconds since the first observation
    tracks = [xy[r] for r in tracks_rows]

    gaps = np.concatenate([np.diff(tm) for tm in times])
    if gaps.size == 0:  # every agent seen once: the gaps between distinct times instead
        gaps = np.diff(np.unique(np.concatenate(times)))
    sample = float(np.median(gaps)) if gaps.size else 1.0
    max_gap = s.max_gap if s.max_gap is not None else GAP_SAMPLES * sample
    max_gap_cmp = max_gap * (1 + 1e-9) + 1e-12  # float noise in t must not open holes

    # --- space.
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    extent = float(max(hi - lo))
    if s.scale is not None:
        scale = float(s.scale)
    elif s.fit:
        scale = (s.canvas - 2 * s.margin) / extent if extent > 0 else 1.0
    else:
        scale = 1.0
    offset = s.canvas / 2 - scale * (lo + hi) / 2 if s.fit else np.zeros(2)

    # --- time.
    median_speed = _median_speed(times, tracks, max_gap_cmp)
    speed = s.speed if s.speed is not None else median_speed
    if s.step_seconds is not None:
        step = float(s.step_seconds)
    elif speed is None:
        raise LfgError(
            "speed",
            "no agent moves, so the step cannot follow the speed; pass a step length "
            "(--step-seconds) or a speed (--speed)",
        )
    else:
        step = 1.0 / (speed * scale)
    t_end = float(max(tm[-1] for tm in times))
    n_steps = int(math.floor(t_end / step + 1e-9)) + 1
    per = n_steps if s.window is None else max(1, int(round(s.window / step)))
    if n_steps > MAX_STEPS:
        raise LfgError(
            "step_seconds",
            f"{t_end:g} s in steps of {step:.3g} s is {n_steps} steps, more than {MAX_STEPS}; "
            "pass a longer step (--step-seconds)",
        )

    # --- resample and cut into games.
    first_k, present_k, pos_k = [], [], []
    for tm, pts in zip(times, tracks, strict=True):
        k0, ok, p = resample_track(tm, pts, scale, offset, 0.0, step, n_steps, max_gap_cmp)
        first_k.append(k0)
        present_k.append(ok)
        pos_k.append(p)
    games = window_games(first_k, present_k, uniq, n_steps, per, s.max_agents)
    n_games = len(games)
    t_max = max(e - b for _, b, e, _ in games)
    n_agents = max(len(m) for *_, m in games)
    if n_games * t_max * n_agents > MAX_CELLS:
        raise LfgError(
            "window",
            f"{n_games} games x {t_max} steps x {n_agents} agents is too big to import; "
            "cut it into shorter games (--window), cap --max-agents or take longer steps",
        )
    agent_pos, agent_present = fill_games(
        games, first_k, present_k, pos_k, t_max, n_agents, s.canvas / 2
    )
    agent_ids = [
        [uniq[i] for i in members] + [None] * (n_agents - len(members)) for *_, members in games
    ]

    # --- goals.
    goal_ids: list[Any] | None = None
    if str(s.goals) == "none":
        goal_src, goal_in = "none", np.zeros((0, 2))
    elif str(s.goals) == "exits":
        goal_src, goal_in = "exits", exit_goals(tracks, lo, hi)
    else:
        goal_src = "file"
        goal_in, goal_ids = _read_goals(Path(s.goals))
    goal_xy = scale * goal_in + offset

    dt_in = step * s.fps if s.fps else step
    meta: dict[str, Any] = {
        "source": "trajectories",
        "input": path.name,
        "columns": s.columns(),
        "n_rows": len(ids),
        "fps": None if s.fps is None else float(s.fps),
        "t_unit": "frame" if s.fps else "s",
        "t0": t0_in,
        "dt": float(dt_in),
        "step_seconds": float(step),
        "n_steps": n_steps,
        "window": None if s.window is None else float(s.window),
        "window_steps": per,
        "game_t0": [t0_in + b * dt_in for _, b, _, _ in games],
        # Every distinct input time: `lfg infer` writes one row per input timestep.
        "input_times": np.unique(t_in).astype(float).tolist(),
        "agent_ids": agent_ids,
        "scale": float(scale),
        "offset": [float(offset[0]), float(offset[1])],
        "fit": bool(s.fit),
        "canvas": float(s.canvas),
        "margin": float(s.margin),
        "speed": None if speed is None else float(speed),
        "median_speed": median_speed,
        "max_gap_seconds": float(max_gap),
        "sample_seconds": sample,
        "max_agents": s.max_agents,
        "goal_source": goal_src,
        "goal_ids": goal_ids,
    }
    ds = recording_dataset(agent_pos, agent_present, goal_xy, games, meta)
    spacing = median_spacing(ds)
    ds.meta["median_spacing"] = spacing
    contact = 2 * GameConfig().body_radius
    if spacing is None:
        warnings.warn(
            f"no two agents are ever present at once ({len(uniq)} agent(s) in the file): "
            "nobody has anyone to follow, so every agent will lead itself",
            UserWarning,
            stacklevel=2,
        )
    elif spacing < contact:
        box = hi - lo
        wanted = GAME_SPACING * scale / spacing
        warnings.warn(
            f"agents sit {spacing:.3g} units apart (median nearest neighbour), inside the "
            f"bodies' contact distance of {contact:g} units: the import scaled the tracks' "
            f"{box[0]:.4g} x {box[1]:.4g} box by {scale:.3g}; --scale {wanted:.3g} puts "
            f"neighbours {GAME_SPACING:g} units apart, as in the 3-player games the shipped "
            "models learned from",
            UserWarning,
            stacklevel=2,
        )
    return ds


# The median nearest-neighbour distance of simulated 3-player games (40 games, seed 0:
# 51 units; 2 players 148, 4 players 18), the scale the shipped 3p model knows.
GAME_SPACING = 50.0


def median_spacing(ds: Dataset, max_steps: int = 256) -> float | None:
    """The median nearest-neighbour distance of present agents over at most `max_steps`
    evenly spread steps of every game; None when no two agents are ever present at once."""
    near = np.concatenate([nearest_distances(ds, g, max_steps) for g in range(ds.n_games)])
    return float(np.median(near)) if near.size else None


def locate(ds: Dataset, agent: list[Any], t: np.ndarray) -> tuple[np.ndarray, ...]:
    """Where input rows (agent id, t in input units) sit in an imported dataset.

    Returns (game, step, column) int64 arrays: the game index in `ds`, the step in that game
    (nearest grid step) and the agent column; all -1 for a row whose agent is not in that
    game (e.g. dropped by `max_agents`) or whose time is outside every game.
    """
    m = ds.meta
    t = np.asarray(t, dtype=np.float64)
    k = np.clip(np.rint((t - m["t0"]) / m["dt"]).astype(np.int64), 0, m["n_steps"] - 1)
    w = k // m["window_steps"]
    k_in = k - w * m["window_steps"]
    by_window = {int(wid): g for g, wid in enumerate(ds.game_id)}
    cols = [{a: c for c, a in enumerate(ids) if a is not None} for ids in m["agent_ids"]]
    game = np.full(len(t), -1, np.int64)
    step = np.full(len(t), -1, np.int64)
    col = np.full(len(t), -1, np.int64)
    for i, (a, wi, ki) in enumerate(zip(agent, w.tolist(), k_in.tolist(), strict=True)):
        g = by_window.get(wi)
        if g is None or a not in cols[g] or ki >= ds.length[g]:
            continue
        game[i], step[i], col[i] = g, ki, cols[g][a]
    return game, step, col
