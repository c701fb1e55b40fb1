"""Checkpoint round trip and every way a model file can be wrong."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_model

import lfg
from lfg.errors import LfgError
from lfg.model.checkpoint import load_model, save_model
from lfg.model.network import ModelConfig


@pytest.fixture(scope="module")
def saved(tmp_path_factory, small_cfg, toy2):
    model = random_model(small_cfg, toy2)
    path = save_model(tmp_path_factory.mktemp("ckpt") / "m.eqx", model, {"note": "test"})
    return model, path


def test_round_trip_same_scores(saved, toy2):
    model, path = saved
    loaded = load_model(path)
    assert loaded.config == model.config
    assert loaded.info["note"] == "test"
    assert loaded.info["lfg_version"] == lfg.__version__
    g = toy2.select(slice(0, 3))
    np.testing.assert_array_equal(loaded.scores(g), model.scores(g))
    for a in ("mean_pp", "std_pp", "mean_pe", "std_pe"):
        np.testing.assert_array_equal(getattr(loaded.params.norm, a), getattr(model.params.norm, a))


def test_missing_file(tmp_path):
    with pytest.raises(LfgError, match="does not exist"):
        load_model(tmp_path / "nope.eqx")


@pytest.mark.parametrize("cut", [0, 5, 30, -1, -40])
def test_truncated(saved, tmp_path, cut):
    blob = saved[1].read_bytes()
    p = tmp_path / "t.eqx"
    p.write_bytes(blob[:cut])
    with pytest.raises(LfgError, match="truncated|not an lfg|corrupted"):
        load_model(p)


def test_corrupted_byte(saved, tmp_path):
    blob = bytearray(saved[1].read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    p = tmp_path / "c.eqx"
    p.write_bytes(bytes(blob))
    with pytest.raises(LfgError, match="corrupted"):
        load_model(p)


def test_not_a_model(tmp_path):
    p = tmp_path / "x.eqx"
    p.write_bytes(b"hello world, this is not a model file at all" * 4)
    with pytest.raises(LfgError, match="not an lfg model"):
        load_model(p)


def test_incompatible_version(saved, tmp_path, monkeypatch):
    model, _ = saved
    monkeypatch.setattr(lfg, "__version__", "7.0.0")
    p = save_model(tmp_path / "v.eqx", model)
    monkeypatch.undo()
    with pytest.raises(LfgError, match="incompatible"):
        load_model(p)


def test_config_not_matching_weights(saved, tmp_path, toy2):
    model, _ = saved
    other = random_model(ModelConfig(hidden=4, downsample=4), toy2)
    # Weights of a hidden-4 model under a hidden-8 config: the loader must refuse.
    bad = type(model.params)(other.params.net, model.params.norm, model.params.config)
    p = save_model(tmp_path / "b.eqx", bad)
    with pytest.raises(LfgError, match="do not match"):
        load_model(p)


def test_atomic_write_leaves_no_temp(saved):
    folder = saved[1].parent
    assert [f.name for f in folder.iterdir()] == ["m.eqx"]
