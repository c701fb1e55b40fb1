"""Replay data: any recorded (database) or simulated (Parquet) game, with a graph overlay.

The leader-follower graph over a game comes from a *scorer*: anything with
`scores(dataset) -> w (G, T, A, A + M)` (rows: a follower's distribution over leaders).
A trained model (`lfg.model`'s `load_model(path)`) is used through this adapter when it
loads; "heading" is a built-in scorer needing no model. The graph shown at each step is
the pruned one (`lfg.graph.prune`, one leader per agent, acyclic) with its scores.
A scorer that is missing or fails leaves the replay without a graph and says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from lfg.data.dataset import Dataset
from lfg.data.parquet import read_dataset
from lfg.errors import LfgError
from lfg.web.db import Database
from lfg.web.export import export_dataset

# Frames sent to the browser at most (longer games are strided).
MAX_FRAMES = 5000


class Scorer(Protocol):
    def scores(self, data: Dataset) -> np.ndarray:
        """w (G, T, A, A + M)."""
        ...


@dataclass(frozen=True)
class HeadingScorer:
    """Built-in scorer: an agent follows what it moves toward.

    w[i, j] is a softmax over candidates j (other present agents, live goals) of
    `beta * cos(angle between i's displacement over `lookback` steps and the direction
    from i to j)`; an agent that has not moved spreads its score evenly.
    """

    lookback: int = 5
    beta: float = 4.0

    def scores(self, data: Dataset) -> np.ndarray:
        pos = data.agent_pos.astype(np.float64)  # (G, T, A, 2)
        g, t, a, _ = pos.shape
        m = data.n_goals
        back = np.maximum(np.arange(t) - self.lookback, 0)
        d = pos - pos[:, back]  # (G, T, A, 2)
        goals = np.broadcast_to(data.goal_pos[:, None].astype(np.float64), (g, t, m, 2))
        ents = np.concatenate([pos, goals], axis=2)  # (G, T, A + M, 2)
        to = ents[:, :, None, :, :] - pos[:, :, :, None, :]  # (G, T, A, A + M, 2)
        dn = np.linalg.norm(d, axis=-1)[..., None]
        tn = np.linalg.norm(to, axis=-1)
        cos = (d[:, :, :, None, :] * to).sum(-1) / np.maximum(dn * tn, 1e-9)
        moving = dn > 1e-6
        logits = np.where(moving, self.beta * cos, 0.0)
        ok = np.concatenate([data.agent_present, data.goal_alive], axis=2)[:, :, None, :]
        ok = ok & ~np.eye(a, a + m, dtype=bool)[None, None]
        logits = np.where(ok, logits, -np.inf)
        logits -= logits.max(axis=-1, keepdims=True)
        e = np.where(ok, np.exp(logits), 0.0)
        w = e / np.maximum(e.sum(axis=-1, keepdims=True), 1e-12)
        return w.astype(np.float32)


def load_model_scorer(path: str | Path) -> Scorer:
    """A trained leadership model as a scorer; `LfgError` saying why if it cannot load."""
    p = Path(path)
    if not p.exists():
        raise LfgError("model", f"no such model file: {p}")
    try:
        from lfg.model import load_model
    except ImportError as e:
        raise LfgError("model", f"the model package is not available ({e})") from None
    try:
        model = load_model(p)
    except LfgError:
        raise
    except Exception as e:
        raise LfgError("model", f"cannot load {p.name}: {e}") from None
    if not callable(getattr(model, "scores", None)):
        raise LfgError("model", f"{p.name} loaded, but it has no scores() method")
    return model


class ReplayService:
    """Games to replay (database and Parquet files) and the scorers offered for them."""

    def __init__(self, data_files: tuple[str, ...] = (), models: tuple[str, ...] = ()) -> None:
        self.files = [Path(f) for f in data_files]
        self._datasets: dict[int, Dataset] = {}
        self.model_paths: dict[str, Path] = {}
        for m in models:
            name, n = Path(m).stem, 2
            while name in self.model_paths or name in ("none", "heading"):
                name, n = f"{Path(m).stem}-{n}", n + 1
            self.model_paths[name] = Path(m)
        self._scorers: dict[str, Scorer | LfgError] = {"heading": HeadingScorer()}

    def model_names(self) -> list[str]:
        return ["none", "heading", *self.model_paths]

    def _file(self, i: int) -> Dataset:
        if not 0 <= i < len(self.files):
            raise LfgError("source", f"no replay file {i}")
        if i not in self._datasets:
            self._datasets[i] = read_dataset(self.files[i])
        return self._datasets[i]

    def list_games(self, db: Database) -> list[dict[str, Any]]:
        out = [
            {
                "source": "db",
                "id": g["id"],
                "label": f"game {g['id']} · study {g['study_id']} · {g['status']} · "
                f"{g['ticks']} steps",
            }
            for g in db.games()
        ]
        for i, f in enumerate(self.files):
            try:
                ds = self._file(i)
            except LfgError as e:
                out.append({"source": f"file{i}", "id": -1, "label": f"{f.name}: {e}"})
                continue
            for gid, n in zip(ds.game_id.tolist(), ds.length.tolist(), strict=True):
                out.append({"source": f"file{i}", "id": gid, "label": f"{f.name} game {gid} · {n}"})
        return out

    def dataset(self, db: Database, source: str, game_id: int) -> Dataset:
        """One game as a one-game `Dataset`."""
        if source == "db":
            if db.game(game_id) is None:
                raise LfgError("id", f"no game {game_id}")
            return export_dataset(db, game_ids=[game_id])
        if source.startswith("file") and source[4:].isdigit():
            ds = self._file(int(source[4:]))
            hit = np.flatnonzero(ds.game_id == game_id)
            if hit.size == 0:
                raise LfgError("id", f"no game {game_id} in {self.files[int(source[4:])].name}")
            sub = ds.select([int(hit[0])])
            n = int(sub.length[0])
            return _trim(sub, n)
        raise LfgError("source", f"unknown source {source!r}")

    def scorer(self, name: str) -> Scorer | None:
        """The named scorer; None for "none"; `LfgError` (remembered) if it cannot load."""
        if name == "none":
            return None
        if name not in self._scorers:
            if name not in self.model_paths:
                raise LfgError("model", f"unknown model {name!r}; allowed {self.model_names()}")
            try:
                self._scorers[name] = load_model_scorer(self.model_paths[name])
            except LfgError as e:
                self._scorers[name] = e
        s = self._scorers[name]
        if isinstance(s, LfgError):
            raise s
        return s

    def build(self, ds: Dataset, model: str) -> dict[str, Any]:
        """The replay of a one-game dataset, with the graph from `model` when it works."""
        n = int(ds.length[0])
        stride = max(1, math.ceil(n / MAX_FRAMES))
        idx = np.arange(0, n, stride)
        cfg = ds.meta.get("config") or {}
        games = ds.meta.get("games") or [{}]
        out: dict[str, Any] = {
            "n_agents": ds.n_agents,
            "n_goals": ds.n_goals,
            "is_robot": ds.is_robot.tolist(),
            "kinds": ds.meta.get("kinds")
            or ["robot" if r else "human" for r in ds.is_robot.tolist()],
            "canvas": float(cfg.get("canvas", 500.0)),
            "capture_radius": float(cfg.get("capture_radius", 20.0)),
            "goal_pos": ds.goal_pos[0].tolist(),
            "pos": ds.agent_pos[0, idx].tolist(),
            "alive": ds.goal_alive[0, idx].tolist(),
            "action": ds.action[0, idx].tolist(),
            "leader_truth": ds.leader[0, idx].tolist(),
            "steps": idx.tolist(),
            "length": n,
            "status": games[0].get("status", "simulated") if ds.meta.get("games") else "file",
            "model": model,
            "graph": None,
            "graph_message": None,
        }
        try:
            scorer = self.scorer(model)
        except LfgError as e:
            out["graph_message"] = f"No graph: {e}"
            return out
        if scorer is None:
            out["graph_message"] = "No graph: no model chosen."
            return out
        try:
            w = np.asarray(scorer.scores(ds), np.float64)
            a, m = ds.n_agents, ds.n_goals
            if w.ndim != 4 or w.shape[0] != 1 or w.shape[2:] != (a, a + m) or w.shape[1] < n:
                raise LfgError(
                    "model", f"scores of shape {w.shape}, expected (1, {n}, {a}, {a + m})"
                )
            w = w[0, :n]
            lead = _prune(w)
        except LfgError as e:
            out["graph_message"] = f"No graph: {e}"
            return out
        except Exception as e:  # a model failing on this game must not break the replay
            out["graph_message"] = f"No graph: the model failed on this game ({e})"
            return out
        out["graph"] = {"w": np.round(w[idx], 3).tolist(), "leader": lead[idx].tolist()}
        return out


def _prune(w: np.ndarray) -> np.ndarray:
    """(T, A) one acyclic leader per agent; argmax where the scores cannot be pruned."""
    from lfg.graph import prune

    a = w.shape[-2]
    off = ~np.eye(a, w.shape[-1], dtype=bool)
    w = np.where(off, np.clip(np.nan_to_num(w), 0.0, None), 0.0)
    s = w.sum(axis=-1, keepdims=True)
    # A row with no mass (nothing scored) becomes uniform over the other columns.
    wn = np.where(s > 0, w / np.where(s > 0, s, 1.0), off / off.sum(axis=-1, keepdims=True))
    try:
        return np.asarray(prune(wn.astype(np.float32), "greedy"), np.int32)
    except LfgError:
        return np.argmax(wn, axis=-1).astype(np.int32)


def _trim(ds: Dataset, n: int) -> Dataset:
    """A one-game dataset cut to its recorded length."""
    return Dataset(
        agent_pos=ds.agent_pos[:, :n],
        agent_present=ds.agent_present[:, :n],
        goal_pos=ds.goal_pos,
        goal_alive=ds.goal_alive[:, :n],
        leader=ds.leader[:, :n],
        action=ds.action[:, :n],
        length=ds.length,
        game_id=ds.game_id,
        is_robot=ds.is_robot,
        meta={k: v for k, v in ds.meta.items() if k != "games"},
    )
