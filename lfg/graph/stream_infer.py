"""Infer the leader-follower graph of a whole dataset, streamed to a Parquet file.

`infer_graphs(ds, model, out_path)` runs every game through `OnlineGraph` (the streaming
model carries every pair's LSTM state, nothing is re-read) in chunks of time steps and
writes one row per (game, t, agent) where the agent is present, one Parquet row group per
chunk, so memory is bounded by a chunk, not by the recording. Scores are updated at every
down-sampled step (0, k, 2k, ...) and held in between, as `OnlineGraph` does.

The rows' t are the input's timesteps: for data from `lfg import trajectories`
(`meta["input_times"]`) every distinct t of the input file, each with the graph at its
nearest game step; for other data, every game step.

Columns (docs/graph.md "Infer the graph of your own data"):
    game: int64 the game's `game_id`.
    t: the input's time value of the step (float64 from the importer's metadata, else the
        int64 step index).
    agent: the input's agent id (int64, or string if any id is a string).
    leader: the leader's agent id, null when the leader is a goal or the agent is an
        initiator. leader_goal: the leader's goal id (int64 index, or the file's id),
        null when the leader is an agent or none.
    score: float32 the pruned edge's weight w[i, leader_i], null for an initiator.
    root: the agent at the top of its chain (`lfg.graph.inference.root_agent`): the agent
        it ultimately follows, itself if it has no agent leader.
    goal: the ultimate goal's id (transitivity), null if the chain ends at an initiator.
    most_influential: bool, the agent with the most transitive followers (at least one)
        among the agents present at the last observation; at most one per (game, t).

An agent that is present at t but was absent at the last observation has no scores yet:
its leader, leader_goal, score and goal are null, its root is itself. Held scores may name
a leader that has left since the last observation.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from lfg.data.dataset import Dataset
from lfg.errors import LfgError, check_int
from lfg.fileio import atomic_output
from lfg.graph.inference import most_influential_leader_unchecked, root_agent_unchecked
from lfg.graph.initiators import INITIATOR_MIN_CONFIDENCE
from lfg.graph.online import OnlineGraph, _update

__all__ = ["COLUMNS", "InputIds", "infer_graphs", "input_ids"]

COLUMNS = (
    "game",
    "t",
    "agent",
    "leader",
    "leader_goal",
    "score",
    "root",
    "goal",
    "most_influential",
)


class InputIds:
    """The input's labels of a dataset: agent ids per game, goal ids, time values.

    Read from `ds.meta` as `lfg import trajectories` writes it (`agent_ids[g][a]`,
    `goal_ids`, `game_t0[g]` + k * `dt`, or `t0` + k * `dt`, or `times[g][k]`); anything
    missing or malformed falls back to the column index / step index.
    """

    def __init__(self, ds: Dataset) -> None:
        meta = ds.meta if isinstance(ds.meta, dict) else {}
        g, a, m = ds.n_games, ds.n_agents, ds.n_goals
        ids = meta.get("agent_ids")
        ok = isinstance(ids, list) and len(ids) == g
        ok = ok and all(isinstance(row, list) and len(row) == a for row in ids)
        rows = [
            [v if ok and isinstance(v, int | str) and not isinstance(v, bool) else c
             for c, v in enumerate(ids[gi] if ok else [None] * a)]
            for gi in range(g)
        ]  # fmt: skip
        self.agent_is_str = any(isinstance(v, str) for row in rows for v in row)
        conv = str if self.agent_is_str else int
        # (G, A) the input id of every agent column of every game.
        self.agents = np.array([[conv(v) for v in row] for row in rows]).reshape(g, a)
        gids = meta.get("goal_ids")
        if not (isinstance(gids, list) and len(gids) == m and all(_scalar(v) for v in gids)):
            gids = list(range(m))
        self.goal_is_str = any(isinstance(v, str) for v in gids)
        gconv = str if self.goal_is_str else int
        self.goals = np.array([gconv(v) for v in gids], dtype=object if m == 0 else None)
        self._t0: list[float] | None = None
        self._dt: float | None = None
        self._times: list[list[float]] | None = None
        dt = meta.get("dt")
        if _number(dt):
            t0s = meta.get("game_t0")
            if isinstance(t0s, list) and len(t0s) == g and all(_number(v) for v in t0s):
                self._t0, self._dt = [float(v) for v in t0s], float(dt)
            elif _number(meta.get("t0")):
                self._t0, self._dt = [float(meta["t0"])] * g, float(dt)
        # The input's own timesteps (`lfg import trajectories`): rows are written at each.
        inp = meta.get("input_times")
        self._input = (
            np.asarray(inp, np.float64)
            if self._t0 is not None and isinstance(inp, list) and all(map(_number, inp))
            else None
        )
        times = meta.get("times")
        rows_ok = isinstance(times, list) and len(times) == g
        rows_ok = rows_ok and all(isinstance(r, list) and all(map(_number, r)) for r in times)
        if self._t0 is None and rows_ok:
            self._times = times

    @property
    def time_is_float(self) -> bool:
        return self._t0 is not None or self._times is not None

    def times(self, game: int, steps: np.ndarray) -> np.ndarray:
        """(n,) the input time of steps `steps` of game `game`."""
        if self._t0 is not None:
            return self._t0[game] + steps * self._dt
        if self._times is not None:
            row = self._times[game]
            known = steps < len(row)
            out = np.full(steps.shape, np.nan)
            out[known] = np.asarray(row, np.float64)[steps[known]]
            return out
        return steps.astype(np.int64)

    def frames(self, game: int, lo: int, hi: int, length: int) -> tuple[np.ndarray, np.ndarray]:
        """(steps, times) of the rows of game `game` in steps [lo, hi): every input
        timestep whose nearest step is there (`input_times`), else every step."""
        if self._input is None:
            steps = np.arange(lo, min(hi, length))
            return steps, self.times(game, steps)
        k = np.rint((self._input - self._t0[game]) / self._dt).astype(np.int64)
        keep = (k >= lo) & (k < min(hi, length))
        return k[keep], self._input[keep]

    def step_of(self, game: int, t: np.ndarray, length: int) -> np.ndarray:
        """(n,) the step of input times `t` of game `game` (-1 where none matches)."""
        t = np.asarray(t, np.float64)
        if self._t0 is not None:
            k = np.rint((t - self._t0[game]) / self._dt).astype(np.int64)
        else:
            grid = self.times(game, np.arange(length)).astype(np.float64)
            k = np.searchsorted(grid, t)
            k = np.where((k < length) & (grid[np.minimum(k, length - 1)] == t), k, -1)
        return np.where((k >= 0) & (k < length), k, -1)


def input_ids(ds: Dataset) -> InputIds:
    """The one place that maps dataset columns/steps to the input's ids and times."""
    return InputIds(ds)


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)


def _scalar(v: Any) -> bool:
    return isinstance(v, int | str) and not isinstance(v, bool)


def _graph_out(graph: OnlineGraph) -> tuple[jax.Array, ...]:
    """Per-agent outputs of the graph at the last observation (see the module docstring)."""
    a = graph.leader.shape[-1]
    seen = graph.stream.prev_present  # present at the last observation
    lead = graph.leader
    score = jnp.take_along_axis(graph.w, jnp.maximum(lead, 0)[..., None], -1)[..., 0]
    score = jnp.where(lead >= 0, score, jnp.nan)
    root = root_agent_unchecked(lead, a)
    best = most_influential_leader_unchecked(
        lead, a, exclude_mask=~seen, w=graph.w, min_followers=1
    )
    return lead, score, root, graph.goal, best, seen


@eqx.filter_jit
def _run_chunk(graph: OnlineGraph, pos, present, alive):
    """Advance G games over a chunk of C raw steps; time-major inputs (C, G, ...)."""
    k = graph.params.config.downsample

    def tick(g: OnlineGraph, *_):
        # Not an observation step: the stream only counts it, scores and graph are held.
        return eqx.tree_at(lambda x: (x.stream.t, x.steps), g, (g.stream.t + 1, g.steps + 1))

    def body(g: OnlineGraph, xs):
        p, pr, al = xs
        g = jax.lax.cond(g.stream.t % k == 0, _update, tick, g, p, pr, al)
        return g, _graph_out(g)

    return jax.lax.scan(body, graph, (pos, present, alive))


def _arrow_ids(values: np.ndarray, valid: np.ndarray, as_str: bool) -> pa.Array:
    typ = pa.string() if as_str else pa.int64()
    vals = values.astype(str) if as_str else values.astype(np.int64)
    return pa.array(vals, type=typ, mask=~valid)


def _schema(ids: InputIds) -> pa.Schema:
    agent = pa.string() if ids.agent_is_str else pa.int64()
    goal = pa.string() if ids.goal_is_str else pa.int64()
    return pa.schema(
        [
            ("game", pa.int64()),
            ("t", pa.float64() if ids.time_is_float else pa.int64()),
            ("agent", agent),
            ("leader", agent),
            ("leader_goal", goal),
            ("score", pa.float32()),
            ("root", agent),
            ("goal", goal),
            ("most_influential", pa.bool_()),
        ]
    )


def infer_graphs(
    ds: Dataset,
    model: Any,
    out_path: str | os.PathLike,
    *,
    chunk_steps: int = 512,
    games_per_batch: int = 64,
    progress: bool = False,
    min_confidence: float = INITIATOR_MIN_CONFIDENCE,
) -> dict[str, Any]:
    """Write the inferred leader-follower graph of every game of `ds` to `out_path`.

    Args:
        ds: a dataset (any number of goals, M = 0 included).
        model: a `LeadershipModel` (`lfg.model.load_model`).
        out_path: the .parquet file to write (atomically: a temporary file, renamed).
        chunk_steps: raw steps per jitted chunk and Parquet row group (memory bound).
        games_per_batch: games streamed side by side. Rows come batch by batch, chunk
            by chunk, each chunk sorted by (game, t, agent).
        progress: show a progress bar (steps x games).
        min_confidence: with no goals, agents less sure of their top leader than this
            lead themselves (`lfg.graph.initiators`; 0: only cycles make initiators).

    Returns:
        A summary: path, games, rows, agents (distinct (game, agent) pairs with a row),
        n_goals, initiators_share (rows of initiators, leader -1, among the rows with
        scores), influential ({game id: the input id of the agent most often most
        influential, or None}).

    Raises:
        LfgError: a bad dataset, model, chunk size or output path.
    """
    from tqdm.auto import tqdm

    if not isinstance(ds, Dataset):
        raise LfgError("data", f"expected a Dataset, got {type(ds).__name__}")
    ds.validate()
    if not hasattr(model, "params") or not hasattr(model, "init_stream"):
        raise LfgError("model", f"expected a LeadershipModel, got {type(model).__name__}")
    for name, v in (("chunk_steps", chunk_steps), ("games_per_batch", games_per_batch)):
        check_int(v, name)
    out = Path(out_path)
    if out.suffix.lower() != ".parquet":
        raise LfgError("out", f"expected a .parquet file, got {str(out)!r}")
    if not out.parent.is_dir():
        raise LfgError("out", f"directory {str(out.parent)!r} does not exist")

    ids = input_ids(ds)
    schema = _schema(ids)
    a, m = ds.n_agents, ds.n_goals
    summary: dict[str, Any] = {"rows": 0, "initiator_rows": 0, "scored_rows": 0, "agents": set()}
    infl_counts: dict[int, dict[Any, int]] = {}
    total = int(ds.length.sum())
    bar = tqdm(total=total, desc="infer", unit="step", disable=not progress)
    with atomic_output(out) as tmp, pq.ParquetWriter(tmp, schema, compression="zstd") as writer:
        for lo in range(0, ds.n_games, games_per_batch):
            games = np.arange(lo, min(lo + games_per_batch, ds.n_games))
            n_t = int(ds.length[games].max())
            graph = OnlineGraph.start(model, ds.goal_pos[games], a, min_confidence)
            for t0 in range(0, n_t, chunk_steps):
                steps = np.arange(t0, t0 + chunk_steps)
                idx = np.minimum(steps, ds.n_steps - 1)
                inside = steps[None, :] < ds.length[games][:, None]  # (B, C)
                pres = ds.agent_present[games][:, idx] & inside[..., None]
                pos = np.where(pres[..., None], ds.agent_pos[games][:, idx], 0.0)
                alive = ds.goal_alive[games][:, idx] & inside[..., None]
                graph, res = _run_chunk(
                    graph,
                    jnp.asarray(pos.swapaxes(0, 1), jnp.float32),
                    jnp.asarray(pres.swapaxes(0, 1)),
                    jnp.asarray(alive.swapaxes(0, 1)),
                )
                res = [np.asarray(r).swapaxes(0, 1) for r in res]  # (B, C, ...)
                table, init, scored = _chunk_table(ds, ids, games, t0, pres, res, schema)
                if table.num_rows:
                    writer.write_table(table)
                _tally(table, init, scored, summary, infl_counts)
                bar.update(int(inside.sum()))
    bar.close()
    return {
        "path": str(out),
        "games": ds.n_games,
        "rows": summary["rows"],
        "agents": len(summary["agents"]),
        "n_goals": m,
        "initiators_share": summary["initiator_rows"] / max(summary["scored_rows"], 1),
        "influential": {
            str(gid): (
                max(c.items(), key=lambda kv: kv[1])[0] if (c := infl_counts.get(gid)) else None
            )
            for gid in ds.game_id.tolist()
        },
    }


def _chunk_table(ds, ids, games, t0, pres, res, schema) -> tuple[pa.Table, int, int]:
    """(rows of one chunk starting at step t0: for every frame (an input timestep, or a
    step) the present agents, sorted by (game, t, agent); the number of initiator rows;
    the number of rows with scores)."""
    a, m = ds.n_agents, ds.n_goals
    lead, score, root, goal, best, seen = res
    n_c = pres.shape[1]
    fb, fc, ft = [], [], []  # every frame: batch row, chunk step, input time
    for bi, gi in enumerate(games):
        steps, tv = ids.frames(int(gi), t0, t0 + n_c, int(ds.length[gi]))
        fb.append(np.full(len(steps), bi))
        fc.append(steps - t0)
        ft.append(tv)
    fb, fc = np.concatenate(fb).astype(np.int64), np.concatenate(fc).astype(np.int64)
    ft = np.concatenate(ft)
    f, s = np.nonzero(pres[fb, fc])  # (frame, agent), frames in (game, t) order
    b, c = fb[f], fc[f]
    g = games[b]
    lead, score, root, goal = (x[b, c, s] for x in (lead, score, root, goal))
    ok = seen[b, c, s]  # scores exist for this agent
    agents = ids.agents
    is_agent = ok & (lead >= 0) & (lead < a)
    is_goal = ok & (lead >= a)
    has_goal = ok & (goal >= 0)
    root = np.where(ok & (root >= 0), root, s)

    def agent_col(col: np.ndarray, valid: np.ndarray) -> pa.Array:
        vals = agents[g, np.clip(col, 0, a - 1)] if len(g) else np.zeros(0, np.int64)
        return _arrow_ids(vals, valid, ids.agent_is_str)

    def goal_col(col: np.ndarray, valid: np.ndarray) -> pa.Array:
        vals = ids.goals[np.clip(col, 0, m - 1)] if m and len(g) else np.zeros(len(g), np.int64)
        return _arrow_ids(vals, valid & (m > 0), ids.goal_is_str)

    times = ft[f]
    cols = [
        pa.array(ds.game_id[g].astype(np.int64)),
        pa.array(times, type=schema.field("t").type),
        agent_col(s, np.ones(len(g), bool)),
        agent_col(lead, is_agent),
        goal_col(lead - a, is_goal),
        pa.array(score.astype(np.float32), type=pa.float32(), mask=~(ok & (lead >= 0))),
        agent_col(root, np.ones(len(g), bool)),
        goal_col(goal, has_goal),
        pa.array(ok & (best[b, c] == s)),
    ]
    n_init = int((ok & (lead < 0)).sum())
    return pa.Table.from_arrays(cols, schema=schema), n_init, int(ok.sum())


def _tally(table: pa.Table, init: int, scored: int, summary: dict, infl_counts: dict) -> None:
    """Add one chunk's rows to the summary (rows, initiators, agents, influential)."""
    if not table.num_rows:
        return
    summary["rows"] += table.num_rows
    summary["initiator_rows"] += init
    summary["scored_rows"] += scored
    game = table.column("game").to_numpy()
    agent = table.column("agent").to_pylist()
    summary["agents"].update(zip(game.tolist(), agent, strict=True))
    infl = table.column("most_influential").to_numpy(zero_copy_only=False)
    for r in np.flatnonzero(infl):
        d = infl_counts.setdefault(int(game[r]), {})
        d[agent[r]] = d.get(agent[r], 0) + 1
