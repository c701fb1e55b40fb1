import hashlib
import os

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lfg.data.parquet import read_dataset, write_dataset
from lfg.data.simulate import simulate_dataset
from lfg.errors import LfgError

FIELDS = [
    "agent_pos",
    "agent_present",
    "goal_pos",
    "goal_alive",
    "leader",
    "action",
    "length",
    "game_id",
    "is_robot",
]


@pytest.fixture(scope="module")
def small():
    return simulate_dataset(2, 2, 24, seed=3, batch=16)


def test_round_trip_is_exact(small, tmp_path):
    p = write_dataset(small, tmp_path / "d.parquet")
    back = read_dataset(p)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(small, f), getattr(back, f), err_msg=f)
    assert back.meta["seed"] == 3 and back.meta["source"] == "simulate"
    assert back.meta["config"]["n_humans"] == 2


def test_same_seed_same_bytes(tmp_path):
    a = write_dataset(simulate_dataset(2, 1, 10, seed=1), tmp_path / "a.parquet")
    b = write_dataset(simulate_dataset(2, 1, 10, seed=1), tmp_path / "b.parquet")
    c = write_dataset(simulate_dataset(2, 1, 10, seed=2), tmp_path / "c.parquet")
    digest = [hashlib.sha256(p.read_bytes()).hexdigest() for p in (a, b, c)]
    assert digest[0] == digest[1] != digest[2]


def test_game_depends_only_on_seed_and_index():
    whole = simulate_dataset(2, 2, 12, seed=5, batch=12)
    split = simulate_dataset(2, 2, 12, seed=5, batch=5)
    n = min(whole.n_steps, split.n_steps)
    np.testing.assert_array_equal(whole.agent_pos[:, :n], split.agent_pos[:, :n])
    np.testing.assert_array_equal(whole.length, split.length)


def test_readable_with_pandas(small, tmp_path):
    p = write_dataset(small, tmp_path / "d.parquet")
    df = pd.read_parquet(p)
    assert len(df) == int(small.length.sum())
    g0 = df[df.game == small.game_id[0]].sort_values("t")
    np.testing.assert_allclose(np.stack(g0.agent_x.to_numpy()), small.agent_pos[0, : len(g0), :, 0])


def test_stored_leaders_are_acyclic_and_balanced():
    ds = simulate_dataset(2, 2, 80, seed=0)
    first = ds.leader[:, 0]
    _, counts = np.unique(first, axis=0, return_counts=True)
    assert counts.tolist() == [10] * 8
    assert (ds.leader == ds.leader[:, :1]).all()  # assigned leaders never change


def test_foreign_truncated_and_missing_files_are_clear_errors(small, tmp_path):
    foreign = tmp_path / "foreign.parquet"
    pq.write_table(pa.table({"x": [1, 2]}), foreign)
    with pytest.raises(LfgError, match="not an lfg dataset"):
        read_dataset(foreign)
    good = write_dataset(small, tmp_path / "good.parquet")
    cut = tmp_path / "cut.parquet"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(LfgError, match="not a readable Parquet"):
        read_dataset(cut)
    with pytest.raises(LfgError, match="no such file"):
        read_dataset(tmp_path / "missing.parquet")
    text = tmp_path / "t.parquet"
    text.write_text("hello")
    with pytest.raises(LfgError):
        read_dataset(text)


def test_failed_write_leaves_no_partial_file(small, tmp_path):
    bad = small.select(slice(0, 2))
    object.__setattr__(bad, "length", np.array([0, 1], np.int32))
    with pytest.raises(LfgError, match="length"):
        write_dataset(bad, tmp_path / "x.parquet")
    assert os.listdir(tmp_path) == []


def test_nan_positions_are_rejected(small):
    bad = small.select([0])
    bad.agent_pos[0, 0, 0, 0] = np.nan
    with pytest.raises(LfgError, match="NaN"):
        bad.validate()
