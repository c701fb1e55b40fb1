"""The edge task's results do not depend on where the job ran (this process or a worker)."""

from __future__ import annotations

import pickle

import numpy as np

from lfg.experiments.edge import edge_policies, run_edge_task
from lfg.model.checkpoint import load_model
from lfg.models import shipped_model_path


def test_edge_scores_are_the_same_after_a_workers_round_trip():
    model = load_model(shipped_model_path("3p"))
    res = run_edge_task(model, edge_policies(model, 4), n_tasks=2, seed=1, steps=60)
    for r in res.values():
        assert r.w_ir.shape == (2, 61) and r.w_ir.dtype == np.float32
        # A worker's result arrives pickled, as a contiguous copy. A strided view of the
        # scores summed in another order in this process: Fig. 7 differed by ~1e-6
        # between the local and the process backend.
        back = pickle.loads(pickle.dumps(r))
        assert r.w_ir.flags.c_contiguous
        np.testing.assert_array_equal(r.w_ir.mean(axis=1), back.w_ir.mean(axis=1))
        assert r.mean == back.mean
