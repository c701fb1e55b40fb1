"""Fit the part of the simulated humans that real people can pin down (ETH/UCY).

Two things are fitted, each evaluated leave-one-scene-out (fit on two scenes, score the
third), in metres and seconds, then converted with lfg's human scale
(`lfg.data.pedestrians.HumanScale`):

1. **When a human starts following** (`FollowRule.range`, `FollowRule.align_cos`), by
   maximum likelihood. Every ordered pair (i, j) in which j walks ahead of i and does not
   come towards it (the rule's fixed conditions) is a sample; the label is whether the two
   walk together (groups.txt). The rule "follow when nearer than r and aligned better
   than a" splits the pairs in two, each with its own rate of walking together; (r, a)
   maximise that two-rate Bernoulli likelihood over a grid.
2. **How strongly a human turns towards where nearby agents head** (`SocialTarget.weight`),
   by matching one statistic in simulation. On real people, a turn over 1.2 s is regressed
   on the neighbours' pull, sum_j exp(-d_ij / R) sin(heading_j - heading_i), over people
   who do not walk together (least squares: the Gaussian maximum likelihood); the slope is
   beta. The same is measured on simulated games for a grid of weights, and the weight
   whose beta is nearest the real one is chosen.

What cannot be fitted from these scenes stays a setting with a sensitivity curve: nobody in
them waits at a goal (impatience), chooses among goals a team must agree on (hysteresis),
or turns towards strangers at all (see `beta` below: so the range R cannot be located).
docs/humans-fit.md has the figures.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lfg.data.pedestrians import (
    HumanScale,
    PairSamples,
    TurnSamples,
    exit_agreement,
    pair_samples,
    tracks_from_scene,
    tracks_from_trajectory,
    turn_samples,
)
from lfg.errors import LfgError

RANGES_M = tuple(float(r) for r in np.round(np.arange(0.5, 6.01, 0.25), 2))
ALIGNS = tuple(float(a) for a in np.round(np.arange(0.0, 0.951, 0.05), 2))
WEIGHTS = (0.0, 15.0, 30.0, 60.0, 120.0, 240.0)
_EPS = 1e-4


@dataclass(frozen=True)
class Onset:
    """A follow-onset rule fitted by the two-rate likelihood."""

    range_m: float
    align_cos: float
    p_follow: float  # rate of walking together among pairs the rule admits
    p_other: float  # and among the rest

    def loglik(self, ps: PairSamples) -> float:
        e = (ps.dist < self.range_m) & (ps.align > self.align_cos)
        p = np.clip(np.where(e, self.p_follow, self.p_other), _EPS, 1 - _EPS)
        y = ps.together
        return float((y * np.log(p) + (1 - y) * np.log(1 - p)).sum())


def fit_onset(ps: PairSamples, ranges=RANGES_M, aligns=ALIGNS) -> Onset:
    """The (range, align) threshold rule of highest two-rate likelihood on `ps`."""
    if len(ps.dist) == 0 or not ps.together.any():
        raise LfgError("data", "no pairs of people walking together to fit the follow rule")
    best: tuple[float, Onset] | None = None
    y = ps.together
    for r in ranges:
        near = ps.dist < r
        for a in aligns:
            e = near & (ps.align > a)
            if not e.any() or e.all():
                continue
            rule = Onset(r, a, float(y[e].mean()), float(y[~e].mean()))
            ll = rule.loglik(ps)
            if best is None or ll > best[0]:
                best = (ll, rule)
    if best is None:
        raise LfgError("data", "no threshold splits the pairs")
    return best[1]


def _base_loglik(train: PairSamples, test: PairSamples) -> float:
    p = float(np.clip(train.together.mean(), _EPS, 1 - _EPS))
    y = test.together
    return float((y * np.log(p) + (1 - y) * np.log(1 - p)).sum())


@dataclass(frozen=True)
class Slope:
    """beta of turn ~ beta * pull (radians per unit pull), its standard error and n."""

    beta: float
    se: float
    n: int


def fit_slope(ts: TurnSamples, range_m: float, clip: float = np.pi / 2) -> Slope:
    """Least-squares slope of the turn on the neighbours' pull within `range_m` metres.

    Turns are clipped to +-`clip` so that the rare U-turn does not decide the slope.
    """
    y = np.clip(ts.turn, -clip, clip)
    s = ts.pull(range_m)
    ss = float(s @ s)
    if len(y) < 3 or ss <= 0:
        return Slope(0.0, float("inf"), len(y))
    beta = float(s @ y) / ss
    resid = y - beta * s
    se = float(np.sqrt((resid @ resid) / (len(y) - 1) / ss))
    return Slope(beta, se, len(y))


def simulated_samples(
    weight: float,
    n_games: int = 200,
    seed: int = 0,
    humans: Any = None,
) -> TurnSamples:
    """Turn samples of simulated teams (5 humans, 3 goals, 3 to capture, no robot) whose
    `SocialTarget.weight` is `weight`; everything else as `humans` (default preset)."""
    import jax

    from lfg.game.config import GameConfig
    from lfg.game.core import reset_batch
    from lfg.game.rollout import play
    from lfg.humans.presets import load_humans

    preset = load_humans(humans)
    rule = preset.humans.target_rule
    if not hasattr(rule, "weight"):
        raise LfgError("humans", "the social weight is fitted for the 'social' target rule")
    h = dataclasses.replace(preset.humans, target_rule=dataclasses.replace(rule, weight=weight))
    config = preset.game(GameConfig(n_humans=5, n_goals=3, capture_count=3))
    k_reset, k_play = jax.random.split(jax.random.key(seed))
    state = reset_batch(k_reset, config, n_games)
    tr = play(k_play, state, config, h)
    tracks = tracks_from_trajectory(
        np.asarray(tr.agent_pos), np.asarray(tr.length), np.asarray(tr.leader)
    )
    return TurnSamples.concat([turn_samples(t) for t in tracks])


def _match(beta_real: float, weights: tuple[float, ...], beta_sim: list[float]) -> float:
    """The weight whose simulated beta is nearest `beta_real` (linear between grid points;
    the end of the grid when the real beta lies beyond it)."""
    b = np.asarray(beta_sim)
    w = np.asarray(weights)
    order = np.argsort(w)
    w, b = w[order], b[order]
    for k in range(len(w) - 1):
        lo, hi = sorted((b[k], b[k + 1]))
        if lo <= beta_real <= hi and b[k + 1] != b[k]:
            return float(w[k] + (beta_real - b[k]) * (w[k + 1] - w[k]) / (b[k + 1] - b[k]))
    return float(w[int(np.argmin(np.abs(b - beta_real)))])


def fit_humans(
    eth_ucy: str | Path,
    weights: tuple[float, ...] = WEIGHTS,
    sim_games: int = 200,
    seed: int = 0,
    scale: HumanScale | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Fit, leave-one-scene-out, and on all scenes; returns every number and a preset.

    Returns {"scale", "onset": {"loso": [...], "all": {...}}, "social": {...},
    "preset": {...}} where "preset" is a `--humans` JSON object of the fitted fields.
    """
    from lfg.humans.task import TaskHumans

    scale = scale or HumanScale()
    root = Path(eth_ucy)
    scenes = (
        sorted(p for p in root.iterdir() if (p / "obsmat.txt").exists()) if root.is_dir() else []
    )
    if len(scenes) < 2:
        raise LfgError("eth_ucy", f"need at least two scene folders with obsmat.txt in {root}")
    tracks = {p.name: tracks_from_scene(p) for p in scenes}
    pairs = {k: pair_samples(t) for k, t in tracks.items()}
    turns = {k: turn_samples(t) for k, t in tracks.items()}
    names = list(tracks)

    loso = []
    for held in names:
        train = PairSamples.concat([pairs[k] for k in names if k != held])
        rule = fit_onset(train)
        test = pairs[held]
        admit = (test.dist < rule.range_m) & (test.align > rule.align_cos)
        y = test.together
        loso.append(
            {
                "held_out": held,
                "range_m": rule.range_m,
                "align_cos": rule.align_cos,
                "loglik_per_pair": rule.loglik(test) / max(1, len(y)),
                "base_loglik_per_pair": _base_loglik(train, test) / max(1, len(y)),
                "precision": float(y[admit].mean()) if admit.any() else float("nan"),
                "recall": float(admit[y].mean()) if y.any() else float("nan"),
                "n_pairs": int(len(y)),
            }
        )
    all_rule = fit_onset(PairSamples.concat(list(pairs.values())))

    range_units = TaskHumans().target_rule.range
    range_m = scale.metres(range_units)
    real = {k: fit_slope(turns[k], range_m) for k in names}
    pooled_all = fit_slope(TurnSamples.concat(list(turns.values())), range_m)
    sim = []
    for w in weights:
        if progress:
            print(f"  simulating weight {w:g} ...", flush=True)
        sim.append(fit_slope(simulated_samples(w, sim_games, seed), range_m))
    sim_beta = [s.beta for s in sim]
    social_loso = []
    for held in names:
        train = fit_slope(TurnSamples.concat([turns[k] for k in names if k != held]), range_m)
        w_fit = _match(train.beta, weights, sim_beta)
        at_fit = float(np.interp(w_fit, weights, sim_beta))
        social_loso.append(
            {
                "held_out": held,
                "train_beta": train.beta,
                "weight": w_fit,
                "sim_beta_at_weight": at_fit,
                "held_out_beta": real[held].beta,
                "held_out_se": real[held].se,
                "error": at_fit - real[held].beta,
            }
        )
    w_all = _match(pooled_all.beta, weights, sim_beta)
    preset = {
        "follow_rule": {
            "range": round(scale.units(all_rule.range_m), 1),
            "align_cos": all_rule.align_cos,
        },
        "target_rule": {"kind": "social", "weight": round(w_all, 1)},
    }
    return {
        "scale": dataclasses.asdict(scale) | {"metres_per_unit": scale.metres_per_unit},
        "scenes": names,
        "onset": {"loso": loso, "all": dataclasses.asdict(all_rule)},
        "social": {
            "range_m": range_m,
            "real": {k: dataclasses.asdict(v) for k, v in real.items()},
            "real_pooled": dataclasses.asdict(pooled_all),
            "weights": list(weights),
            "sim": [dataclasses.asdict(s) for s in sim],
            "loso": social_loso,
            "weight": w_all,
            "bound_only": bool(w_all == min(weights) and pooled_all.beta < min(sim_beta)),
        },
        "exits": {k: exit_agreement(t) for k, t in tracks.items()},
        "preset": preset,
    }
