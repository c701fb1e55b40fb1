"""Does a leadership model trained on some movement models work on another?

Leave one model out (issue 22): for each movement model h of `lfg.data.movement`, train a
general model on all the others, fit its initiator threshold on their games, and score it
on games of h beside every baseline. No setting is chosen on h: the recipe is fixed, the
threshold comes from the training models' own validation games, and the held-out games
come from a seed of their own.

Every game goes through `lfg.data.frame.to_frame` first (spacing and speed in one frame),
so that models in body lengths, metres and canvas units meet in one set of units.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import jax
import numpy as np
from tqdm.auto import tqdm

from lfg.data.dataset import Dataset
from lfg.data.frame import Frame, to_frame
from lfg.data.movement import MOVEMENT_MODELS, movement_model
from lfg.errors import LfgError, check_int
from lfg.experiments.eval_graph import evaluate_graph_result
from lfg.fileio import atomic_write
from lfg.graph.baselines import baseline_scorers
from lfg.graph.initiators import drop_unsure_leaders_numpy
from lfg.graph.mflica import mflica_factions
from lfg.model.checkpoint import load_model
from lfg.model.recipes import recipe
from lfg.model.train import train

__all__ = [
    "BASELINES",
    "format_table",
    "write_results",
    "FoldResult",
    "MovementTransfer",
    "MovementTransferSettings",
    "Score",
    "leave_one_model_out",
]

BASELINES = ("heading", "directional_correlation", "mflica", "nearest", "front")
# Streams of jax.random.fold_in(key(seed), stream * 100 + model index): train, fit, test.
_TRAIN, _FIT, _TEST = 1, 2, 3


@dataclass(frozen=True)
class MovementTransferSettings:
    """The experiment, fixed before any held-out score is seen.

    Attributes:
        models: the movement models, each held out in turn.
        train_games, fit_games, test_games: games per model for training, for fitting the
            initiator threshold (training models only) and for testing (held-out model).
        steps, batch_size, downsample: the `cpu` recipe's optimiser steps, its batch and
            the model's observation stride (in frame steps: 2 is 2 observations a
            spacing, about the recorded models' own rate).
        thresholds: initiator confidences tried on the training models' fit games.
        frame: the common frame of every game. stride: evaluate every k-th step.
        blocks: test games are scored in this many blocks, for the spread.
        seed: seeds the games and the training.
        n_agents, n_steps: every model's slots and steps per game (None: each model's
            own defaults; the assigned-leader game takes n_steps as its time limit).
        held_out: the folds to run, by held-out model (None: every model in turn).
    """

    models: tuple[str, ...] = ("assigned", "couzin", "delayed_following", "social_force")
    train_games: int = 300
    fit_games: int = 40
    test_games: int = 100
    steps: int = 2000
    batch_size: int = 64
    downsample: int = 2
    thresholds: tuple[float, ...] = (0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95)
    frame: Frame = field(default_factory=Frame)
    stride: int = 5
    blocks: int = 5
    seed: int = 0
    n_agents: int | None = None
    n_steps: int | None = None
    held_out: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if len(self.models) < 2:
            raise LfgError("models", "need at least 2 models: one held out, one to train on")
        unknown = [m for m in self.models if m not in MOVEMENT_MODELS]
        if unknown:
            raise LfgError("models", f"unknown {unknown}; allowed: {', '.join(MOVEMENT_MODELS)}")
        if self.held_out is not None and not set(self.held_out) <= set(self.models):
            raise LfgError("held_out", f"must name some of the models {list(self.models)}")
        if len(set(self.models)) != len(self.models):
            raise LfgError("models", f"repeated names in {list(self.models)}")
        counts = ("train_games", "fit_games", "test_games", "steps", "batch_size", "downsample")
        for name in (*counts, "stride"):
            check_int(getattr(self, name), name, 1)
        check_int(self.blocks, "blocks", 1)
        if self.blocks > self.test_games:
            raise LfgError("blocks", f"must be <= test_games ({self.test_games})")
        if not self.thresholds or any(not 0.0 <= t < 1.0 for t in self.thresholds):
            raise LfgError("thresholds", "need one or more confidences in [0, 1)")


@dataclass(frozen=True)
class Score:
    """One method on one held-out model: means and standard deviations over blocks."""

    root_accuracy: float | None
    root_accuracy_sd: float | None
    initiator_f_score: float | None
    initiator_f_score_sd: float | None
    leader_accuracy: float | None
    n_examples: int


@dataclass(frozen=True)
class FoldResult:
    """The held-out model, the threshold fitted on the others, and every method's score."""

    held_out: str
    trained_on: tuple[str, ...]
    threshold: float
    threshold_root_accuracy: dict[float, float | None]
    train_seconds: float
    model_path: str
    scores: dict[str, Score]

    @property
    def best_baseline(self) -> str:
        """The baseline with the highest root accuracy (mFLICA's own factions included)."""
        rows = {k: v for k, v in self.scores.items() if k != "model"}
        return max(rows, key=lambda k: rows[k].root_accuracy or -1.0)


@dataclass(frozen=True)
class MovementTransfer:
    settings: MovementTransferSettings
    folds: tuple[FoldResult, ...]


def _games(s: MovementTransferSettings, name: str, stream: int, n: int) -> Dataset:
    i = list(MOVEMENT_MODELS).index(name)
    key = jax.random.fold_in(jax.random.key(s.seed), stream * 100 + i)
    size: dict[str, int] = {}
    if s.n_agents is not None:
        size["n_agents"] = s.n_agents
    if s.n_steps is not None:
        size["max_steps" if name == "assigned" else "n_steps"] = s.n_steps
    # A game in which no two agents are ever present at once has nobody to follow.
    return to_frame(movement_model(name, **size).simulate(key, n), s.frame, drop_undefined=True)


def _thresholded(model: Any, threshold: float):
    def scores(ds: Dataset) -> np.ndarray:
        return drop_unsure_leaders_numpy(model.scores(ds), threshold)

    return scores


def _mean_sd(xs: list[float | None]) -> tuple[float | None, float | None]:
    v = [x for x in xs if x is not None]
    if not v:
        return None, None
    return float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else 0.0


def _fit_threshold(
    s: MovementTransferSettings, model: Any, fit: list[Dataset]
) -> tuple[float, dict[float, float | None]]:
    """The confidence with the best pooled root accuracy on the fit games (ties: lower)."""
    raw = [model.scores(ds) for ds in fit]
    out: dict[float, float | None] = {}
    for t in s.thresholds:
        hits = known = 0.0
        for ds, w in zip(fit, raw, strict=True):
            res = evaluate_graph_result(
                ds, {"model": lambda _d, w=w, t=t: drop_unsure_leaders_numpy(w, t)}, stride=s.stride
            )
            fa = res.factions["model"]
            hits += (fa.root_accuracy or 0.0) * fa.n_root_examples
            known += fa.n_root_examples
        out[t] = hits / known if known else None
    best = max(s.thresholds, key=lambda t: (out[t] or -1.0, -t))
    return best, out


def _score(s: MovementTransferSettings, test: Dataset, scorers: dict) -> dict[str, Score]:
    blocks = np.array_split(np.arange(test.n_games), s.blocks)
    per: dict[str, list] = {}
    for idx in blocks:
        res = evaluate_graph_result(
            test.select(idx),
            scorers,
            stride=s.stride,
            faction_scorers={"mflica_factions": mflica_factions},
        )
        for name, fa in res.factions.items():
            acc = res.details[name].accuracy_examples if name in res.details else None
            per.setdefault(name, []).append((fa, acc))
    out = {}
    for name, rows in per.items():
        root = _mean_sd([fa.root_accuracy for fa, _ in rows])
        f = _mean_sd([fa.initiator_f_score for fa, _ in rows])
        acc = _mean_sd([a for _, a in rows])[0]
        out[name] = Score(root[0], root[1], f[0], f[1], acc, sum(fa.n_examples for fa, _ in rows))
    return out


def leave_one_model_out(
    s: MovementTransferSettings, out_dir: str | Path, progress: bool = True
) -> MovementTransfer:
    """Every fold of the experiment; model files go to `out_dir/general-without-<h>.eqx`."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    folds = []
    held_out = s.models if s.held_out is None else s.held_out
    bar = tqdm(held_out, desc="leave one model out", disable=not progress)
    for held in bar:
        bar.set_postfix_str(held)
        others = tuple(m for m in s.models if m != held)
        train_sets = [_games(s, m, _TRAIN, s.train_games) for m in others]
        path = out_dir / f"general-without-{held}.eqx"
        cfg = recipe(
            "cpu",
            steps=s.steps,
            batch_size=s.batch_size,
            downsample=s.downsample,
            seed=s.seed,
            val_every=s.steps,
        )
        res = train(train_sets, cfg, path)
        model = load_model(path)
        threshold, curve = _fit_threshold(
            s, model, [_games(s, m, _FIT, s.fit_games) for m in others]
        )
        base = baseline_scorers()
        scorers = {"model": _thresholded(model, threshold), **{k: base[k] for k in BASELINES}}
        scores = _score(s, _games(s, held, _TEST, s.test_games), scorers)
        folds.append(
            FoldResult(held, others, threshold, curve, float(res.wall_s), str(path), scores)
        )
    return MovementTransfer(s, tuple(folds))


def format_table(r: MovementTransfer) -> str:
    """A markdown table: one row per (held-out model, method), root accuracy and initiator
    F-score as mean +- sd over blocks of test games; the best baseline is marked."""
    lines = [
        "| held out | method | root accuracy | initiator F | leader accuracy |",
        "|---|---|---|---|---|",
    ]

    def num(m: float | None, sd: float | None = None) -> str:
        if m is None:
            return "-"
        return f"{m:.3f}" if sd is None else f"{m:.3f} +- {sd:.3f}"

    for f in r.folds:
        best = f.best_baseline
        for name, sc in f.scores.items():
            label = name + (f" (threshold {f.threshold:g})" if name == "model" else "")
            label += " (best baseline)" if name == best else ""
            lines.append(
                f"| {f.held_out} | {label} | {num(sc.root_accuracy, sc.root_accuracy_sd)} | "
                f"{num(sc.initiator_f_score, sc.initiator_f_score_sd)} | "
                f"{num(sc.leader_accuracy)} |"
            )
    return "\n".join(lines) + "\n"


def write_results(r: MovementTransfer, out_dir: str | Path) -> tuple[Path, Path]:
    """`out_dir/transfer.json` and `out_dir/transfer.md`, each written whole or not at all."""
    out_dir = Path(out_dir)
    body = asdict(r)
    for f in body["folds"]:
        f["threshold_root_accuracy"] = {str(k): v for k, v in f["threshold_root_accuracy"].items()}
    text = json.dumps(body, indent=1) + "\n"
    js = atomic_write(out_dir / "transfer.json", lambda p: p.write_text(text))
    md = atomic_write(out_dir / "transfer.md", lambda p: p.write_text(format_table(r)))
    return js, md
