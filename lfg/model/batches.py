"""Training examples: the split by game and the batch of every step.

An example is one (game, follower) sequence of down-sampled observations; every
observation with a known leader (and a present follower) is a labelled target.

Two ways to cut sequences, both exact whole-history LSTMs at inference:

* whole games (`tbptt=None`, the paper's "each game fed as a sequence"): per step one
  dataset is drawn (probability proportional to its examples), then a length bucket of it
  (games sorted by length into `length_buckets` groups), then `batch_size` examples of
  that bucket, cut to the bucket's longest game. Shapes are fixed per (dataset, bucket).
* truncated back-propagation (`tbptt=L`): each dataset keeps `batch_size` lanes, each
  running through one example L observations per step with its LSTM state carried from
  the previous chunk (no gradient through the carry); a lane whose game is over takes a
  new random example and restarts from the zero state. The model thus sees every game
  from its start, exactly as streaming does, at a fraction of the cost per step.

The draw of step n is a pure function of (seed, n) and of the saved lanes, so a resumed
run continues exactly where an interrupted one stopped.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax import Array

from lfg.data.dataset import Dataset
from lfg.errors import LfgError
from lfg.model.network import LSTMState, zero_lstm_state
from lfg.model.preprocess import Sampled, downsample_dataset


def split_games(
    n_games: int, val_fraction: float, seed: int, index: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(train, validation) game indices of dataset number `index` (split by game).

    At least one game goes to each side; the split depends only on the arguments.
    """
    perm = np.random.default_rng([seed, 1, index]).permutation(n_games)
    n_val = min(max(1, round(val_fraction * n_games)), n_games - 1)
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


@dataclass(frozen=True)
class Split:
    """One dataset, down-sampled and split by game.

    Attributes:
        name: e.g. "2a2g" (2 agents, 2 goals), made unique across datasets.
        train, val: the down-sampled training and (capped) validation games.
        examples: (E, 2) int32 (game, follower) training examples.
        buckets: example ids by length group; bucket_len: observations kept per bucket.
    """

    name: str
    train: Sampled
    val: Sampled
    examples: np.ndarray
    buckets: tuple[np.ndarray, ...]
    bucket_len: tuple[int, ...]


def check_datasets(datasets: Any) -> list[Dataset]:
    """Validate the training datasets; raise `LfgError` naming the problem."""
    if not isinstance(datasets, list | tuple) or not datasets:
        raise LfgError("datasets", "need a non-empty list of Dataset")
    for i, ds in enumerate(datasets):
        if not isinstance(ds, Dataset):
            raise LfgError(f"datasets[{i}]", f"expected a Dataset, got {type(ds).__name__}")
        try:
            ds.validate()
        except LfgError as e:
            raise LfgError(f"datasets[{i}].{e.field}", str(e).split(": ", 1)[-1]) from None
        if not np.issubdtype(ds.agent_pos.dtype, np.floating):
            raise LfgError(
                f"datasets[{i}].agent_pos", f"must be floating point, got {ds.agent_pos.dtype}"
            )
        if not np.issubdtype(ds.leader.dtype, np.integer):
            raise LfgError(f"datasets[{i}].leader", f"must be integer, got {ds.leader.dtype}")
        if ds.n_games < 2:
            raise LfgError(f"datasets[{i}]", "needs at least 2 games (split by game)")
    canvases = {_canvas(ds) for ds in datasets} - {None}
    if len(canvases) > 1:
        raise LfgError("datasets", f"mismatched schemas: different canvases {sorted(canvases)}")
    return list(datasets)


def _canvas(ds: Dataset) -> float | None:
    m = ds.meta or {}
    c = m.get("canvas", (m.get("config") or {}).get("canvas"))
    return None if c is None else float(c)


def make_splits(
    datasets: list[Dataset],
    *,
    downsample: int,
    val_fraction: float,
    val_max_games: int,
    batch_size: int,
    length_buckets: int,
    seed: int,
) -> list[Split]:
    """Down-sample and split every dataset; check the batch fits each one."""
    splits = []
    for i, ds in enumerate(datasets):
        tr_idx, val_idx = split_games(ds.n_games, val_fraction, seed, i)
        sampled = downsample_dataset(ds, downsample)
        tr, va = sampled.select(tr_idx), sampled.select(val_idx[:val_max_games])
        name = f"{ds.n_agents}a{ds.n_goals}g"
        has_label = ((tr.label >= 0) & tr.present).any(axis=1)  # (G, A)
        games, followers = np.nonzero(has_label)
        examples = np.stack([games, followers], 1).astype(np.int32)
        if len(examples) < batch_size:
            raise LfgError(
                "batch_size",
                f"{batch_size} is larger than dataset {i} ({name}): it has {len(examples)} "
                "labelled (game, follower) training examples",
            )
        n_b = max(1, min(length_buckets, len(examples) // batch_size))
        order = np.argsort(tr.n_obs[examples[:, 0]], kind="stable")
        buckets = tuple(np.array_split(order, n_b))
        lens = tuple(int(tr.n_obs[examples[b, 0]].max()) for b in buckets)
        splits.append(Split(name, tr, va, examples, buckets, lens))
    names = [s.name for s in splits]
    return [
        replace(s, name=f"{s.name}_{i}") if names.count(s.name) > 1 else s
        for i, s in enumerate(splits)
    ]


def fingerprint(datasets: list[Dataset]) -> str:
    """A cheap identity of the training data (a resumed run must see the same data)."""
    h = hashlib.sha256()
    for ds in datasets:
        h.update(repr((ds.n_games, ds.n_steps, ds.n_agents, ds.n_goals)).encode())
        for a in (ds.length, ds.leader[:, 0], ds.agent_pos[:, 0], ds.goal_pos):
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _pick_dataset(rng: np.random.Generator, splits: list[Split]) -> int:
    sizes = np.array([len(s.examples) for s in splits], float)
    return int(rng.choice(len(splits), p=sizes / sizes.sum()))


def draw_whole(splits: list[Split], batch_size: int, seed: int, step: int):
    """(dataset index, batch) of step `step` in whole-game mode.

    batch: pos (B, L, A, 2), present (B, L, A), goal_pos (B, M, 2), alive (B, L, M),
    label (B, L, A), followers (B, 1); L is the drawn bucket's length.
    """
    rng = np.random.default_rng([seed, 2, step])
    d = _pick_dataset(rng, splits)
    sp = splits[d]
    bsz = np.array([len(b) for b in sp.buckets], float)
    b = int(rng.choice(len(sp.buckets), p=bsz / bsz.sum()))
    ex = sp.examples[rng.choice(sp.buckets[b], batch_size, replace=False)]
    g, f = ex[:, 0], ex[:, 1]
    ln = sp.bucket_len[b]
    tr = sp.train
    return d, (
        tr.pos[g, :ln],
        tr.present[g, :ln],
        tr.goal_pos[g],
        tr.alive[g, :ln],
        tr.label[g, :ln],
        f[:, None],
    )


class Lanes(eqx.Module):
    """Truncated-BPTT lanes of one dataset (B = batch size).

    Attributes:
        example: (B,) int32 example id each lane runs through.
        offset: (B,) int32 next observation of that example.
        state: the carried LSTM state, (B, 1, A - 1, H) and (B, 1, M, H).
    """

    example: Array
    offset: Array
    state: LSTMState


def init_lanes(splits: list[Split], batch_size: int, hidden: int) -> list[Lanes]:
    """Lanes that all start a new example at the first step."""
    out = []
    for s in splits:
        a, m = s.train.n_agents, s.train.n_goals
        out.append(
            Lanes(
                example=jnp.zeros(batch_size, jnp.int32),
                offset=jnp.full(batch_size, np.iinfo(np.int32).max, jnp.int32),
                state=zero_lstm_state((batch_size, 1), a - 1, m, hidden),
            )
        )
    return out


def draw_tbptt(splits: list[Split], lanes: list[Lanes], chunk: int, seed: int, step: int):
    """(dataset index, batch, reset, advanced lane bookkeeping) of step `step`.

    batch: as `draw_whole` with L = chunk + 1: observation 0 of the window is the one
    before the chunk (it only provides the previous positions, and is absent when the
    chunk starts a game); reset (B,) bool marks lanes that start a new example.
    """
    rng = np.random.default_rng([seed, 2, step])
    d = _pick_dataset(rng, splits)
    sp, ln = splits[d], lanes[d]
    tr = sp.train
    ex = np.asarray(ln.example).copy()
    off = np.asarray(ln.offset).copy()
    n_obs_ex = tr.n_obs[sp.examples[ex, 0]]
    reset = off >= n_obs_ex
    ex[reset] = rng.integers(0, len(sp.examples), int(reset.sum()))
    off[reset] = 0
    g, f = sp.examples[ex, 0], sp.examples[ex, 1]
    raw = off[:, None] + np.arange(-1, chunk)[None]  # (B, chunk + 1)
    s_max = tr.pos.shape[1]
    inside = (raw >= 0) & (raw < s_max)
    idx = np.clip(raw, 0, s_max - 1)
    gg = g[:, None]
    batch = (
        tr.pos[gg, idx],
        tr.present[gg, idx] & inside[..., None],
        tr.goal_pos[g],
        tr.alive[gg, idx] & inside[..., None],
        np.where(inside[..., None], tr.label[gg, idx], -1).astype(np.int16),
        f[:, None],
    )
    return d, batch, reset, (ex.astype(np.int32), (off + chunk).astype(np.int32))
