"""Training the pairwise leadership model (paper Sec. III-A "Implementation Details").

Each example is a (game, follower) sequence of down-sampled observations from the start
of the game; every observation with a known leader is a labelled target (cross-entropy
of the softmax over that follower's candidates), so a batch of 250 examples trains on
every (follower, observation) of 250 followers at once. Validation accuracy is the
fraction of labelled (game, follower, observation) examples of held-out games whose
argmax candidate is the label; the split is by game. How sequences are cut into batches
(whole games or truncated-BPTT chunks) is described in `lfg.model.batches`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import optax

from lfg.data.dataset import Dataset
from lfg.errors import LfgError, check_int
from lfg.model.batches import (
    Lanes,
    check_datasets,
    draw_tbptt,
    draw_whole,
    fingerprint,
    init_lanes,
    make_splits,
    split_games,
)
from lfg.model.bundle import LeadershipModel
from lfg.model.checkpointer import Checkpointer, Resumed
from lfg.model.features import DEFAULT_FEATURES, validate_features
from lfg.model.inference import evaluate, example_terms, time_major_pairs
from lfg.model.network import (
    LSTMState,
    ModelConfig,
    ModelParams,
    PairwiseNet,
    candidate_mask,
    init_params,
    sequence_logits,
)
from lfg.model.preprocess import Normaliser, candidate_labels, fit_normaliser
from lfg.model.train_log import TrainLogger
from lfg.model.train_state import Chunk, TrainingState

__all__ = [
    "TrainConfig",
    "TrainResult",
    "TrainingState",
    "make_state_step",
    "make_train_step",
    "split_games",
    "train",
]

Array = jax.Array
SCHEDULES = ("constant", "cosine")


@dataclass(frozen=True)
class TrainConfig:
    """Training recipe. Defaults are the paper's (Sec. III-A): 100k steps, batch 250,
    learning rate 1e-4, hidden size 64, Adam with gradient clipping.

    Attributes:
        steps: optimiser steps. batch_size: (game, follower) examples per step.
        lr: peak learning rate. schedule: "constant" or "cosine" (linear warm-up over
            `warmup_steps`, then cosine decay to `lr * final_lr_ratio`).
        clip_norm: global gradient-norm clip.
        hidden, features, downsample: the model (see `ModelConfig`).
        val_fraction: share of each dataset's games held out (split by game).
        val_every: steps between validations (each also writes the checkpoint, CSV, PNG).
        val_max_games: validate on at most this many held-out games per dataset.
        length_buckets: length groups per dataset (less padding, more compilations).
        tbptt: None trains on whole games from their start (the paper); an integer L
            trains by truncated back-propagation through chunks of L observations with
            the LSTM state carried across chunks (`lfg.model.batches`). Validation always
            scores whole games.
        seed: seeds the initial weights, the split and the batch draws.
    """

    steps: int = 100_000
    batch_size: int = 250
    lr: float = 1e-4
    schedule: str = "constant"
    warmup_steps: int = 0
    final_lr_ratio: float = 0.01
    clip_norm: float = 1.0
    hidden: int = 64
    features: tuple[str, ...] = DEFAULT_FEATURES
    downsample: int = 10
    val_fraction: float = 0.1
    val_every: int = 1000
    val_max_games: int = 2000
    length_buckets: int = 4
    tbptt: int | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "features", validate_features(self.features))
        ints = {
            "steps": 1, "batch_size": 1, "val_every": 1, "val_max_games": 1,
            "length_buckets": 1, "warmup_steps": 0, "hidden": 1, "downsample": 1,
        }  # fmt: skip
        for name, lo in ints.items():
            object.__setattr__(self, name, check_int(getattr(self, name), name, lo))
        if not isinstance(self.seed, int):
            raise LfgError("seed", f"must be an integer, got {self.seed!r}")
        if self.tbptt is not None and (
            not isinstance(self.tbptt, int) or isinstance(self.tbptt, bool) or self.tbptt < 1
        ):
            raise LfgError("tbptt", f"must be None or an integer >= 1, got {self.tbptt!r}")
        for name in ("lr", "clip_norm"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise LfgError(name, f"must be a finite number > 0, got {v!r}")
        if not 0.0 < self.val_fraction < 1.0:
            raise LfgError("val_fraction", f"must be in (0, 1), got {self.val_fraction!r}")
        if not 0.0 <= self.final_lr_ratio <= 1.0:
            raise LfgError("final_lr_ratio", f"must be in [0, 1], got {self.final_lr_ratio!r}")
        if self.schedule not in SCHEDULES:
            raise LfgError("schedule", f"must be one of {SCHEDULES}, got {self.schedule!r}")

    @property
    def model_config(self) -> ModelConfig:
        return ModelConfig(hidden=self.hidden, features=self.features, downsample=self.downsample)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["features"] = list(self.features)
        return d


@dataclass
class TrainResult:
    """What `train` returns. history: one dict per validation (the CSV rows)."""

    model: LeadershipModel
    history: list[dict[str, Any]]
    out_path: Path
    csv_path: Path
    png_path: Path
    steps: int
    wall_s: float
    val_acc: float
    extra: dict[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------- step


def batch_loss(
    params: ModelParams,
    batch: tuple,
    init: LSTMState | None = None,
    drop_first: bool = False,
) -> tuple[Array, LSTMState]:
    """Mean cross-entropy over the labelled (observation, example) entries of a batch.

    Args:
        batch: pos (B, L, A, 2), present (B, L, A), goal_pos (B, M, 2), alive (B, L, M),
            label (B, L, A) full leader columns, followers (B, 1).
        init: carried LSTM state (truncated BPTT), None for the zero state.
        drop_first: observation 0 only supplies previous positions (truncated BPTT).
    Returns (loss, LSTM state after the last observation).
    """
    pos, present, goal_pos, alive, label, followers = batch
    n_a, n_m = pos.shape[2], goal_pos.shape[1]
    pairs = time_major_pairs(params, pos, present, goal_pos, alive, followers)
    lab_full = jnp.take_along_axis(jnp.swapaxes(label, 0, 1), followers[None], -1)
    f_present = jnp.take_along_axis(jnp.swapaxes(present, 0, 1), followers[None], -1)
    if drop_first:
        pairs, lab_full, f_present = jax.tree.map(lambda a: a[1:], (pairs, lab_full, f_present))
    logits, final = sequence_logits(params, pairs, init)  # (L, B, 1, C)
    lab = candidate_labels(lab_full, followers, n_a, n_m)
    ok, nll = example_terms(logits, candidate_mask(pairs), lab, f_present)
    return nll.sum() / jnp.maximum(ok.sum(), 1), final


def _schedule(cfg: TrainConfig):
    if cfg.schedule == "cosine":
        return optax.warmup_cosine_decay_schedule(
            0.0,
            cfg.lr,
            min(cfg.warmup_steps, cfg.steps - 1),
            cfg.steps,
            cfg.lr * cfg.final_lr_ratio,
        )
    if cfg.warmup_steps > 0:
        return optax.linear_schedule(0.0, cfg.lr, cfg.warmup_steps)
    return cfg.lr


def make_optimizer(cfg: TrainConfig) -> optax.GradientTransformation:
    """Global-norm clipping then Adam on the configured learning-rate schedule."""
    return optax.chain(optax.clip_by_global_norm(cfg.clip_norm), optax.adam(_schedule(cfg)))


def _update(
    optimizer: optax.GradientTransformation,
    params: ModelParams,
    opt_state,
    batch: tuple,
    init: LSTMState | None = None,
    reset=None,
):
    """One optimiser update of `params.net` on `batch` (the statistics stay fixed).

    `init` is the carried LSTM state of a truncated-BPTT step (zeroed where `reset`), None
    for whole sequences from the zero state. Returns (net, opt_state, loss, final LSTM
    state).
    """
    if init is not None:
        keep = ~reset[:, None, None, None]
        init = jax.tree.map(lambda x: jnp.where(keep, x, 0.0), init)

    def loss_fn(n):
        return batch_loss(ModelParams(n, params.norm, params.config), batch, init, init is not None)

    (loss, final), grads = eqx.filter_value_and_grad(loss_fn, has_aux=True)(params.net)
    updates, opt_state = optimizer.update(grads, opt_state, eqx.filter(params.net, eqx.is_array))
    return eqx.apply_updates(params.net, updates), opt_state, loss, jax.lax.stop_gradient(final)


def make_state_step(optimizer: optax.GradientTransformation, max_traces: int):
    """The jitted, pure `train_step(state, batch, chunk=None) -> (state, metrics)`.

    `chunk=None` trains on whole sequences from the zero state; a `Chunk` makes it a
    truncated-BPTT step from the carried LSTM state of lanes `chunk.dataset`, whose lanes
    the new state holds advanced. metrics: {"loss": () mean cross-entropy of the batch}.
    `max_traces` is the number of distinct inputs planned (batch shapes, and datasets in
    truncated BPTT): a retrace beyond it (a shape leaking from data) fails loudly instead
    of silently recompiling.
    """

    def train_step(state: TrainingState, batch: tuple, chunk: Chunk | None = None):
        p, lanes = state.params, state.lanes
        if chunk is None:
            net, opt_state, loss, _ = _update(optimizer, p, state.opt_state, batch)
        else:
            d = chunk.dataset
            net, opt_state, loss, final = _update(
                optimizer, p, state.opt_state, batch, lanes[d].state, chunk.reset
            )
            lanes = (*lanes[:d], Lanes(chunk.example, chunk.offset, final), *lanes[d + 1 :])
        params = ModelParams(net, p.norm, p.config)
        return TrainingState(params, opt_state, state.step + 1, lanes), {"loss": loss}

    jitted = eqx.filter_jit(eqx.debug.assert_max_traces(train_step, max_traces=max_traces))

    def call(state: TrainingState, batch: tuple, chunk: Chunk | None = None):
        # Always pass `chunk` positionally: filter_jit keys on the call's form, so a
        # default and an explicit None would otherwise be two traces.
        return jitted(state, batch, chunk)

    call.__wrapped__ = jitted  # `eqx.debug.get_num_traces(call)` counts the traces
    return call


def make_train_step(optimizer: optax.GradientTransformation, config: ModelConfig, max_traces: int):
    """The bare jitted update without a `TrainingState` (`lfg.model.bench` times it).

    `step(net, norm, opt_state, batch)` trains on whole sequences from the zero state;
    `step(net, norm, opt_state, batch, init, reset)` is a truncated-BPTT step from the
    carried state `init` (zeroed where `reset`). Returns (net, opt_state, loss, final
    LSTM state). `max_traces` as in `make_state_step`.
    """

    def step(net: PairwiseNet, norm: Normaliser, opt_state, batch, init=None, reset=None):
        return _update(optimizer, ModelParams(net, norm, config), opt_state, batch, init, reset)

    return eqx.filter_jit(eqx.debug.assert_max_traces(step, max_traces=max_traces))


# --------------------------------------------------------------------------- train


def _resolve_init(init_from: Any, mcfg: ModelConfig) -> ModelParams | None:
    if init_from is None:
        return None
    if isinstance(init_from, LeadershipModel):
        params = init_from.params
    else:
        from lfg.model.checkpoint import load_model

        params = load_model(init_from).params
    if params.config != mcfg:
        raise LfgError(
            "init_from",
            f"model config {params.config.to_dict()} differs from the training config "
            f"{mcfg.to_dict()} (hidden, features and downsample must match)",
        )
    return params


def train(
    datasets: list[Dataset],
    config: TrainConfig | None = None,
    out_path: str | Path = "model.eqx",
    init_from: str | Path | LeadershipModel | None = None,
    progress: bool = True,
    resume: bool = True,
) -> TrainResult:
    """Train (or fine-tune, or resume) a pairwise leadership model.

    Args:
        datasets: one or more `Dataset`s; sizes may differ (e.g. 2- and 3-player data).
        config: the recipe (default: the paper's, `TrainConfig()`).
        out_path: the checkpoint file, rewritten atomically at every validation; the CSV
            log and the accuracy plot go next to it (same stem, .csv and .png).
        init_from: a model file or `LeadershipModel` to fine-tune from; its weights and its
            preprocessing statistics are reused (the weights were trained against them).
        progress: show a tqdm bar with the loss and the validation accuracy.
        resume: if `out_path` holds a checkpoint of this same run (same config and data),
            continue from it; otherwise an existing file is an error unless resume=False.
    Returns a `TrainResult`. Raises `LfgError` for bad input before any training.
    """
    cfg = TrainConfig() if config is None else config
    if not isinstance(cfg, TrainConfig):
        raise LfgError("config", f"expected a TrainConfig, got {type(cfg).__name__}")
    datasets = check_datasets(datasets)
    splits = make_splits(
        datasets,
        downsample=cfg.downsample,
        val_fraction=cfg.val_fraction,
        val_max_games=cfg.val_max_games,
        batch_size=cfg.batch_size,
        length_buckets=1 if cfg.tbptt else cfg.length_buckets,
        seed=cfg.seed,
    )
    state, ckpt, log = _start(cfg, datasets, splits, Path(out_path), init_from, resume, progress)
    train_step = _cached_step(_step_key(cfg), _planned_shapes(splits, cfg))
    try:
        for i in range(int(state.step), cfg.steps):
            batch, chunk = _draw(splits, state, cfg, i)
            state, metrics = train_step(state, batch, chunk)
            step = i + 1  # optimiser steps done
            due = step % cfg.val_every == 0 or step == cfg.steps
            log.step(step, metrics["loss"], due)
            if due:
                row = log.validation(step, _validate(state.params, splits, cfg, step))
                ckpt.save(state, log.history, row["wall_s"], log.cpu())
                log.write()
    except KeyboardInterrupt:
        # Keep the progress so far: a rerun with resume=True continues from here.
        ckpt.save(state, log.history, log.wall(), log.cpu())
        raise
    finally:
        log.close()
    steps, wall, history = int(state.step), log.wall(), log.history
    info = {"kind": "train", "run": ckpt.run_id, "step": steps, "wall_s": wall, "history": history}
    return TrainResult(
        model=LeadershipModel(state.params, info),
        history=history,
        out_path=ckpt.path,
        csv_path=log.csv_path,
        png_path=log.png_path,
        steps=steps,
        wall_s=wall,
        val_acc=history[-1]["val_acc"] if history else float("nan"),
        extra={
            "n_train_examples": {s.name: len(s.examples) for s in splits},
            "buckets": {s.name: s.bucket_len for s in splits},
        },
    )


def _start(cfg: TrainConfig, datasets, splits, out_path: Path, init_from, resume, progress):
    """(initial TrainingState, checkpointer, logger) of a run: resumed from the checkpoint
    of this same run at `out_path`, or fresh (from `init_from`, or new weights and
    statistics fitted on the training games)."""
    run_id = {"train_config": cfg.to_dict(), "data": fingerprint(datasets)}
    named = init_from is not None and not isinstance(init_from, LeadershipModel)
    ckpt = Checkpointer(out_path, run_id, str(init_from) if named else None)
    optimizer = make_optimizer(cfg)
    lanes = init_lanes(splits, cfg.batch_size, cfg.hidden) if cfg.tbptt else []
    got = ckpt.resume(optimizer, lanes, resume)
    if got is None:
        mcfg = cfg.model_config
        params = _resolve_init(init_from, mcfg)
        if params is None:
            norm = fit_normaliser([s.train for s in splits], mcfg.features)
            params = init_params(mcfg, jax.random.PRNGKey(cfg.seed), norm)
        opt_state = optimizer.init(eqx.filter(params.net, eqx.is_array))
        got = Resumed(TrainingState.create(params, opt_state, 0, lanes), 0.0, 0.0, [])
    csv_path, png_path = out_path.with_suffix(".csv"), out_path.with_suffix(".png")
    start = int(got.state.step)
    log = TrainLogger(
        cfg.steps, start, got.history, csv_path, png_path, progress, got.wall_s, got.cpu_s
    )
    return got.state, ckpt, log


def _draw(splits, state: TrainingState, cfg: TrainConfig, step: int):
    """(batch, chunk) of step `step`: chunk is None for whole games."""
    if cfg.tbptt:
        d, batch, reset, (ex, off) = draw_tbptt(splits, state.lanes, cfg.tbptt, cfg.seed, step)
        return batch, Chunk(d, reset, ex, off)
    _, batch = draw_whole(splits, cfg.batch_size, cfg.seed, step)
    return batch, None


def _validate(params: ModelParams, splits, cfg: TrainConfig, step: int) -> dict[str, Any]:
    """Validation metrics: accuracy per dataset (and at the last observation), pooled
    accuracy and loss, and the learning rate at `step`."""
    row: dict[str, Any] = {}
    tot_n = tot_c = 0
    tot_loss = 0.0
    for s in splits:
        m = evaluate(params, s.val)
        row[f"val_acc_{s.name}"] = m["acc"]
        row[f"val_acc_last_{s.name}"] = m["acc_last"]
        tot_n += m["n"]
        tot_c += m["acc"] * m["n"]
        tot_loss += m["loss"] * m["n"]
    row["val_acc"] = tot_c / max(tot_n, 1)
    row["val_loss"] = tot_loss / max(tot_n, 1)
    row["lr"] = float(_lr_at(cfg, step))
    return row


def _planned_shapes(splits, cfg: TrainConfig) -> tuple:
    """Every distinct input of the compiled step this run will use: (agents, goals,
    observations) per batch shape, and per dataset in truncated BPTT (a chunk updates its
    dataset's lanes, so the dataset index is part of the compiled step)."""
    if cfg.tbptt:
        return tuple(
            (d, s.train.n_agents, s.train.n_goals, cfg.tbptt + 1) for d, s in enumerate(splits)
        )
    shapes = {(s.train.n_agents, s.train.n_goals, n) for s in splits for n in s.bucket_len}
    return tuple(sorted(shapes))


def _step_key(cfg: TrainConfig) -> TrainConfig:
    """`cfg` with the fields that do not change the compiled step set to defaults."""
    keep = {"lr", "schedule", "warmup_steps", "final_lr_ratio", "clip_norm", "hidden"}
    keep |= {"features", "downsample", "batch_size", "tbptt"}
    if cfg.schedule == "cosine":
        keep.add("steps")
    return TrainConfig(**{k: v for k, v in cfg.__dict__.items() if k in keep})


@lru_cache(maxsize=16)
def _cached_step(cfg: TrainConfig, shapes: tuple):
    """One compiled step per (recipe, planned shapes): reruns, resumes and tests in one
    process reuse the compilations instead of tracing a fresh closure each time."""
    return make_state_step(make_optimizer(cfg), max_traces=len(shapes))


def _lr_at(cfg: TrainConfig, step: int) -> float:
    sched = _schedule(cfg)
    return float(sched(step)) if callable(sched) else float(sched)
