"""Recorded browser games -> the one `Dataset` / Parquet schema of synthetic data.

A game with n ticks becomes n + 1 records, as `lfg.game.play` records them: record t holds
the state before step t and the action taken in it; the last record is the final state
with action -1. The ground-truth leader of a person is their assigned leader (constant),
of a simulated human its model's leader, of the robot -1. Every game is exported, ended
early or not (its status is in meta["games"]), unless `complete_only`.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

import lfg
from lfg.data.dataset import Dataset
from lfg.data.parquet import write_dataset
from lfg.errors import LfgError
from lfg.web.db import Database


def game_dataset_parts(game: dict[str, Any], ticks: list[dict[str, Any]]) -> dict[str, Any]:
    """Dense arrays of one game: pos (T, A, 2), alive (T, M), leader and action (T, A)."""
    a = len(game["kinds"])
    m = len(game["goal_pos"])
    n = len(ticks)
    if [r["t"] for r in ticks] != list(range(n)):
        raise LfgError("db", f"game {game['id']}: its ticks are not 0..{n - 1} (corrupt log)")
    pos = np.zeros((n + 1, a, 2), np.float32)
    pos[0] = np.asarray(game["agent_pos0"], np.float32)
    alive = np.ones((n + 1, m), bool)
    action = np.full((n + 1, a), -1, np.int8)
    leader = np.tile(np.asarray(game["leader"], np.int16), (n + 1, 1))
    for r in ticks:
        t = r["t"]
        pos[t + 1] = np.asarray(r["pos"], np.float32)
        alive[t + 1] = np.asarray(r["alive"], bool)
        action[t] = np.asarray(r["actions"], np.int8)
        leader[t] = np.asarray(r["leader"], np.int16)
    if n:
        leader[n] = leader[n - 1]
    return {
        "pos": pos,
        "alive": alive,
        "action": action,
        "leader": leader,
        "goal_pos": np.asarray(game["goal_pos"], np.float32),
        "length": n + 1,
    }


def _game_meta(g: dict[str, Any]) -> dict[str, Any]:
    return {
        "game_id": g["id"],
        "study": g["study_id"],
        "status": g["status"],
        "end_reason": g["end_reason"],
        "kinds": g["kinds"],
        "assigned_leader": g["leader"],
        "leader_config": g["leader_index"],
        "seed": g["seed"],
        "robot": g["team"].get("robot"),
        "robot_task": g["task"],
        "sim_model": g["team"].get("sim_model") if g["team"].get("sim_humans") else None,
        "tick_rate": g["tick_rate"],
        "started_at": g["started_at"],
        "ended_at": g["ended_at"],
    }


def export_dataset(
    db: Database,
    study: str | None = None,
    complete_only: bool = False,
    game_ids: list[int] | None = None,
) -> Dataset:
    """The recorded games (of one study, complete only, or the given ids) as a `Dataset`."""
    if study is not None and db.study(study) is None:
        known = [s["id"] for s in db.studies()]
        raise LfgError("study", f"no study {study!r}; studies: {known}")
    games = db.games(study, complete_only)
    if game_ids is not None:
        want = set(game_ids)
        games = [g for g in games if g["id"] in want]
    if not games:
        what = f" of study {study!r}" if study else ""
        raise LfgError("games", f"no {'complete ' if complete_only else ''}games{what} to export")
    shapes = {(len(g["kinds"]), len(g["goal_pos"]), tuple(g["kinds"])) for g in games}
    if len(shapes) > 1:
        raise LfgError(
            "study",
            "games of different team sizes cannot share one file "
            f"(agents, goals, kinds: {sorted(shapes)}); export one study at a time (--study)",
        )
    parts = [game_dataset_parts(g, db.ticks(g["id"])) for g in games]
    t_max = max(p["length"] for p in parts)
    a = parts[0]["pos"].shape[1]

    def pad(x: np.ndarray, fill: Any = None) -> np.ndarray:
        extra = t_max - x.shape[0]
        if extra == 0:
            return x
        if fill is None:  # after its end a game repeats its last record (lfg.data)
            tail = np.repeat(x[-1:], extra, axis=0)
        else:
            tail = np.full((extra,) + x.shape[1:], fill, x.dtype)
        return np.concatenate([x, tail])

    kinds = games[0]["kinds"]
    configs = [g["config"] for g in games]
    rates = {g["tick_rate"] for g in games}
    meta = {
        "source": "browser",
        "package_version": lfg.__version__,
        "study": study,
        "complete_only": complete_only,
        "config": configs[0] if all(c == configs[0] for c in configs) else None,
        "canvas": float(configs[0].get("canvas", 500.0)),
        # One game step lasts one server tick.
        "step_seconds": 1.0 / rates.pop() if len(rates) == 1 else None,
        "kinds": kinds,
        "games": [_game_meta(g) for g in games],
        "db_schema_version": db.schema_version(),
        "exported_at": time.time(),
    }
    ds = Dataset(
        agent_pos=np.stack([pad(p["pos"]) for p in parts]),
        agent_present=np.ones((len(parts), t_max, a), bool),
        goal_pos=np.stack([p["goal_pos"] for p in parts]),
        goal_alive=np.stack([pad(p["alive"]) for p in parts]),
        leader=np.stack([pad(p["leader"]) for p in parts]),
        action=np.stack([pad(p["action"], -1) for p in parts]),
        length=np.array([p["length"] for p in parts], np.int32),
        game_id=np.array([g["id"] for g in games], np.int64),
        is_robot=np.array([k == "robot" for k in kinds], bool),
        meta=meta,
    )
    ds.validate()
    return ds


def export_parquet(
    db_url: str, out: str | Path, study: str | None = None, complete_only: bool = False
) -> Dataset:
    """Export from the database at `db_url` to the Parquet file `out` (atomically)."""
    out = Path(out)
    if out.suffix != ".parquet":
        raise LfgError("out", f"must end in .parquet, got {str(out)!r}")
    if out.is_dir():
        raise LfgError("out", f"{out} is a directory")
    db = Database(db_url, create=False)
    try:
        ds = export_dataset(db, study, complete_only)
    finally:
        db.close()
    write_dataset(ds, out)
    return ds
