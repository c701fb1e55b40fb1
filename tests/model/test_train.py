"""Training: learning, determinism, resume, fine-tuning, logs and bad input."""

from __future__ import annotations

import csv
import importlib

import equinox as eqx
import jax
import numpy as np
import pytest
from toy import toy_dataset

from lfg.errors import LfgError
from lfg.model.batches import init_lanes, make_splits
from lfg.model.checkpoint import load_model
from lfg.model.inference import evaluate
from lfg.model.network import init_params
from lfg.model.preprocess import downsample_dataset, fit_normaliser
from lfg.model.train import TrainConfig, TrainingState, split_games, train

# `lfg.model.train` the attribute is the function; the module holds the internals we patch.
train_mod = importlib.import_module("lfg.model.train")

TINY = dict(hidden=8, downsample=4, batch_size=8, length_buckets=1, val_every=30)


def _leaves(model):
    return [np.asarray(x) for x in jax.tree.leaves(model.params.net)]


def _sq_norm(model) -> float:
    return sum(
        float(np.sum(np.asarray(x, np.float64) ** 2)) for x in jax.tree.leaves(model.params.net)
    )


@pytest.fixture(scope="module")
def learned(tmp_path_factory, toy2):
    cfg = TrainConfig(steps=60, lr=1e-2, **TINY)
    out = tmp_path_factory.mktemp("run") / "m.eqx"
    return cfg, train([toy2], cfg, out, progress=False)


@pytest.fixture(scope="module")
def tbptt_run(tmp_path_factory, toy2):
    cfg = TrainConfig(steps=40, lr=1e-2, tbptt=3, **{**TINY, "val_every": 20})
    return cfg, train([toy2], cfg, tmp_path_factory.mktemp("tb") / "a.eqx", progress=False)


def test_tiny_model_overfits(learned, toy2):
    cfg, res = learned
    assert res.steps == 60 and len(res.history) == 2
    # The loss falls clearly from the uniform start (log 3 = 1.1 with 3 candidates) ...
    assert res.history[-1]["train_loss"] < 0.4 * np.log(3)
    # ... and the model fits its training games.
    tr_idx, _ = split_games(toy2.n_games, cfg.val_fraction, cfg.seed, 0)
    fit = evaluate(res.model.params, downsample_dataset(toy2, cfg.downsample).select(tr_idx))
    assert fit["acc"] > 0.75 and fit["loss"] < 0.5


def test_outputs_written(learned):
    cfg, res = learned
    assert res.out_path.is_file() and res.png_path.is_file()
    rows = list(csv.DictReader(res.csv_path.open()))
    assert [int(r["step"]) for r in rows] == [30, 60]
    assert {"val_acc", "val_acc_2a2g", "train_loss", "wall_s"} <= set(rows[0])
    m = load_model(res.out_path)
    assert m.info["step"] == 60 and m.info["run"]["train_config"] == cfg.to_dict()


def test_determinism_and_resume(learned, toy2, tmp_path, monkeypatch):
    cfg, res = learned
    # Same seed -> same parameters; the interrupted-and-resumed run ends identical too.
    real_draw = train_mod.draw_whole

    def interrupt(splits, batch_size, seed, step):
        if step == 40:
            raise KeyboardInterrupt
        return real_draw(splits, batch_size, seed, step)

    out = tmp_path / "r.eqx"
    monkeypatch.setattr(train_mod, "draw_whole", interrupt)
    with pytest.raises(KeyboardInterrupt):
        train([toy2], cfg, out, progress=False)
    assert load_model(out).info["step"] == 40  # saved on interrupt, between validations
    monkeypatch.setattr(train_mod, "draw_whole", real_draw)
    resumed = train([toy2], cfg, out, progress=False)
    assert resumed.steps == 60
    for a, b in zip(_leaves(resumed.model), _leaves(res.model), strict=True):
        np.testing.assert_array_equal(a, b)
    # A finished run resumes as a no-op.
    again = train([toy2], cfg, out, progress=False)
    assert again.history == resumed.history


def test_tbptt_learns_and_resumes_exactly(tbptt_run, toy2, tmp_path, monkeypatch):
    cfg, full = tbptt_run
    assert full.history[-1]["train_loss"] < 0.6 * np.log(3)
    real_draw = train_mod.draw_tbptt

    def interrupt(splits, lanes, chunk, seed, step):
        if step == 25:
            raise KeyboardInterrupt
        return real_draw(splits, lanes, chunk, seed, step)

    out = tmp_path / "b.eqx"
    monkeypatch.setattr(train_mod, "draw_tbptt", interrupt)
    with pytest.raises(KeyboardInterrupt):
        train([toy2], cfg, out, progress=False)
    monkeypatch.setattr(train_mod, "draw_tbptt", real_draw)
    resumed = train([toy2], cfg, out, progress=False)
    # The carried lane states were saved too: the resumed run is bit-identical.
    for a, b in zip(_leaves(resumed.model), _leaves(full.model), strict=True):
        np.testing.assert_array_equal(a, b)


def test_resume_refuses_other_run(learned, toy2):
    cfg, res = learned
    other = TrainConfig(**{**cfg.to_dict(), "lr": 5e-3})
    with pytest.raises(LfgError, match="different config"):
        train([toy2], other, res.out_path, progress=False)


# Recorded from the training loop before it was restructured around `TrainingState` (the
# refactor left every run bit-identical), on an AVX-512 CPU: (step, train_loss, val_loss,
# val_acc, val_acc_last) per validation, and the sum of squared weights at the end.
PINNED = {
    "whole": (
        [(30, 0.78960347, 0.91853275, 0.675, 0.75), (60, 0.22220014, 1.18401594, 0.575, 0.75)],
        293.6455968,
    ),
    "tbptt": (
        [(20, 0.84983027, 1.05997715, 0.5, 0.5), (40, 0.64219767, 1.02146988, 0.65, 0.75)],
        274.2601617,
    ),
    "curve": (
        [
            (5, 1.07104886, 1.05961599, 0.65, 0.75),
            (10, 1.01272392, 1.01863022, 0.675, 0.75),
            (15, 1.09092736, 0.98492861, 0.675, 0.75),
            (20, 0.85851389, 1.00542517, 0.7, 0.75),
        ],
        260.9335658,
    ),
}

# The losses depend on the CPU's instruction set (XLA picks other kernels and summation
# orders). Spread measured over four targets (the recording's AVX-512, and AVX2, AVX and
# SSE4.2 via XLA_FLAGS=--xla_cpu_max_isa=..., jax 0.10.2; docs/testing.md):
#   whole: loss 2.6e-5 at step 30, 6.1e-3 at step 60 (60 steps at lr 1e-2 amplify it);
#          squared norm 2.2e-4 relative;
#   tbptt, curve: at most 2.6e-6, squared norm 3.5e-7 relative.
# Each tolerance is about ten times its spread; accuracies (counts of games) were equal on
# all four and stay exact.
LOSS_ATOL = {"whole": (3e-4, 0.05), "tbptt": (3e-5,), "curve": (3e-5,)}
SQ_RTOL = {"whole": 3e-3, "tbptt": 1e-5, "curve": 1e-5}


def _check_pinned(res, name):
    rows, sq = PINNED[name]
    got = [
        (r["step"], r["train_loss"], r["val_loss"], r["val_acc"], r["val_acc_last_2a2g"])
        for r in res.history
    ]
    assert [g[0] for g in got] == [r[0] for r in rows]
    atols = LOSS_ATOL[name]
    for i, (g, r) in enumerate(zip(got, rows, strict=True)):
        atol = atols[min(i, len(atols) - 1)]
        np.testing.assert_allclose(g[1:3], r[1:3], rtol=0, atol=atol, err_msg=f"{name} {g[0]}")
        assert g[3:] == r[3:], f"{name} step {g[0]}: accuracies {g[3:]} != {r[3:]}"
    assert _sq_norm(res.model) == pytest.approx(sq, rel=SQ_RTOL[name])


def test_pinned_results(learned, tbptt_run, toy2, tmp_path):
    """Seeded tiny runs give the recorded losses and metrics on any x86-64 CPU, within
    the measured spread between instruction sets (whole games, truncated BPTT, and a
    20-step loss curve whose training loss is that of steps 5, 10, 15, 20)."""
    _check_pinned(learned[1], "whole")
    _check_pinned(tbptt_run[1], "tbptt")
    cfg = TrainConfig(steps=20, lr=1e-2, **{**TINY, "val_every": 5})
    _check_pinned(train([toy2], cfg, tmp_path / "c.eqx", progress=False), "curve")


def _fresh_state(cfg, ds):
    splits = make_splits(
        [ds],
        downsample=cfg.downsample,
        val_fraction=cfg.val_fraction,
        val_max_games=cfg.val_max_games,
        batch_size=cfg.batch_size,
        length_buckets=1,
        seed=cfg.seed,
    )
    norm = fit_normaliser([s.train for s in splits], cfg.features)
    params = init_params(cfg.model_config, jax.random.PRNGKey(cfg.seed), norm)
    opt = train_mod.make_optimizer(cfg)
    lanes = init_lanes(splits, cfg.batch_size, cfg.hidden) if cfg.tbptt else ()
    return splits, opt, TrainingState.create(params, opt.init(params.net), 0, lanes)


@pytest.mark.parametrize("tbptt", [None, 2])
def test_train_step_compiles_once(toy2, tbptt):
    """`train_step` is pure and traces once over many same-shaped batches: the state it
    returns (weights, optimiser state, step, lanes) feeds the next call unchanged in type."""
    cfg = TrainConfig(lr=1e-2, tbptt=tbptt, **{**TINY, "downsample": 8})  # short: cheap
    splits, opt, state0 = _fresh_state(cfg, toy2)
    step = train_mod.make_state_step(opt, max_traces=1)
    state = state0
    for i in range(6):
        batch, chunk = train_mod._draw(splits, state, cfg, i)
        state, metrics = step(state, batch, chunk)
    assert eqx.debug.get_num_traces(step) == 1
    assert int(state.step) == 6 and np.isfinite(float(metrics["loss"]))
    # Pure: the same input state gives the same output, and is itself left as it was.
    batch, chunk = train_mod._draw(splits, state0, cfg, 0)
    a, _ = step(state0, batch, chunk)
    b, _ = step(state0, batch, chunk)
    assert int(state0.step) == 0
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    # A batch of another shape (a shape leaking from data) fails loudly.
    short = tuple(x if i in (2, 5) else x[:, :-1] for i, x in enumerate(batch))
    with pytest.raises(RuntimeError, match="traced"):
        step(state, short, chunk)


def test_retrace_guard(learned, toy2):
    """The run's compiled step allows its planned shapes only: a leaked shape fails loudly."""
    cfg, res = learned
    step = train_mod._cached_step(train_mod._step_key(cfg), ((2, 2, 10),))
    opt_state = train_mod.make_optimizer(cfg).init(res.model.params.net)
    state = TrainingState.create(res.model.params, opt_state, 60)
    s = downsample_dataset(toy2, cfg.downsample)
    g = np.arange(cfg.batch_size)
    batch = (
        s.pos[g],
        s.present[g],
        s.goal_pos[g],
        s.alive[g],
        s.label[g],
        np.zeros((8, 1), np.int32),
    )
    step(state, batch)  # planned: no retrace
    short = tuple(x[:, :7] if x.ndim > 2 and i != 2 else x for i, x in enumerate(batch))
    with pytest.raises(RuntimeError, match="traced"):
        step(state, short)


def test_different_seed_differs(toy2):
    a = init_params(TrainConfig(**TINY).model_config, jax.random.PRNGKey(0))
    b = init_params(TrainConfig(**TINY).model_config, jax.random.PRNGKey(0))
    c = init_params(TrainConfig(**TINY).model_config, jax.random.PRNGKey(1))
    la, lb, lc = (jax.tree.leaves(x.net) for x in (a, b, c))
    assert all((np.asarray(x) == np.asarray(y)).all() for x, y in zip(la, lb, strict=True))
    assert not all((np.asarray(x) == np.asarray(y)).all() for x, y in zip(la, lc, strict=True))


def test_finetune_two_datasets(learned, toy2, toy3, tmp_path):
    cfg, res = learned
    ft_cfg = TrainConfig(**{**cfg.to_dict(), "steps": 10, "val_every": 10})
    ft = train([toy2, toy3], ft_cfg, tmp_path / "ft.eqx", init_from=res.out_path, progress=False)
    row = ft.history[-1]
    assert {"val_acc_2a2g", "val_acc_3a2g"} <= set(row)
    # Fine-tuning keeps the statistics the weights were trained with.
    np.testing.assert_array_equal(ft.model.params.norm.mean_pp, res.model.params.norm.mean_pp)
    bad = TrainConfig(**{**ft_cfg.to_dict(), "hidden": 4})
    with pytest.raises(LfgError, match="init_from"):
        train([toy2], bad, tmp_path / "ft2.eqx", init_from=res.out_path, progress=False)


def test_statistics_from_training_games_only(toy2):
    cfg = TrainConfig(**TINY)
    tr_idx, val_idx = split_games(toy2.n_games, cfg.val_fraction, cfg.seed, 0)
    assert len(set(tr_idx) & set(val_idx)) == 0 and len(tr_idx) + len(val_idx) == toy2.n_games

    def stats(ds):
        s = downsample_dataset(ds, cfg.downsample)
        return fit_normaliser([s.select(tr_idx)], cfg.features)

    base = stats(toy2)
    pos = toy2.agent_pos.copy()
    pos[val_idx] = pos[val_idx] * 0.5 + 7.0  # change only validation games
    moved_val = stats(type(toy2)(**{**toy2.__dict__, "agent_pos": pos}))
    np.testing.assert_array_equal(base.mean_pp, moved_val.mean_pp)
    np.testing.assert_array_equal(base.std_pe, moved_val.std_pe)
    pos = toy2.agent_pos.copy()
    pos[tr_idx[:3]] += 5.0
    moved_tr = stats(type(toy2)(**{**toy2.__dict__, "agent_pos": pos}))
    assert not np.array_equal(base.mean_pe, moved_tr.mean_pe)


def test_train_normaliser_matches_split(learned, toy2):
    cfg, res = learned
    tr_idx, _ = split_games(toy2.n_games, cfg.val_fraction, cfg.seed, 0)
    s = downsample_dataset(toy2, cfg.downsample).select(tr_idx)
    want = fit_normaliser([s], cfg.features)
    np.testing.assert_allclose(res.model.params.norm.mean_pp, want.mean_pp, rtol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"features": ("follower_vel", "nope")}, "features"),
        ({"lr": float("nan")}, "lr"),
        ({"steps": 0}, "steps"),
        ({"schedule": "exp"}, "schedule"),
        ({"val_fraction": 1.0}, "val_fraction"),
    ],
)
def test_bad_config(kwargs, field):
    with pytest.raises(LfgError) as e:
        TrainConfig(**kwargs)
    assert e.value.field == field


def test_bad_data(toy2, tmp_path):
    cfg = TrainConfig(steps=1, **TINY)
    out = tmp_path / "x.eqx"
    with pytest.raises(LfgError, match="non-empty"):
        train([], cfg, out, progress=False)
    with pytest.raises(LfgError, match="Dataset"):
        train([np.zeros(3)], cfg, out, progress=False)
    pos = toy2.agent_pos.copy()
    pos[0, 3, 1, 0] = np.nan
    nan_ds = type(toy2)(**{**toy2.__dict__, "agent_pos": pos})
    with pytest.raises(LfgError, match="NaN"):
        train([nan_ds], cfg, out, progress=False)
    with pytest.raises(LfgError, match="batch_size"):
        train([toy2], TrainConfig(**{**cfg.to_dict(), "batch_size": 500}), out, progress=False)
    bad_shape = type(toy2)(**{**toy2.__dict__, "leader": toy2.leader[:, :5]})
    with pytest.raises(LfgError, match="leader"):
        train([bad_shape], cfg, out, progress=False)
    other = toy_dataset(n_games=4, n_agents=2, n_goals=2, n_steps=40)
    other = type(other)(**{**other.__dict__, "meta": {"canvas": 100.0}})
    first = type(toy2)(**{**toy2.__dict__, "meta": {"canvas": 500.0}})
    with pytest.raises(LfgError, match="mismatched schemas"):
        train([first, other], cfg, out, progress=False)
    assert not out.exists()  # nothing was written for bad input


def test_existing_foreign_file_is_not_overwritten(toy2, tmp_path):
    out = tmp_path / "keep.eqx"
    out.write_bytes(b"precious")
    cfg = TrainConfig(steps=1, **TINY)
    with pytest.raises(LfgError):
        train([toy2], cfg, out, progress=False)
    assert out.read_bytes() == b"precious"
