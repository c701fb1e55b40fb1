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


def test_an_edge_sweep_job_gives_each_preset_its_own_jobs_result_and_compiles_once():
    import jax

    from lfg.experiments.claims import run_edge_job, run_edge_sweep_job
    from lfg.experiments.compile_clock import traces
    from lfg.humans.presets import load_humans

    path = str(shipped_model_path("3p"))
    base = load_humans("default").to_dict()
    # The lone edge human walks to its goal: the field's weights show after some steps.
    sweep = [base, {**base, "theta_goal": 0.2, "theta_crowd": 0.8, "body_radius": 6.0}]
    args = (path, 2, 1, 100)
    alone = [run_edge_job(*args, h, 4) for h in sweep]
    before = traces()
    together = run_edge_sweep_job(*args, sweep, 4)
    assert together == alone and together[0] != together[1]
    # The second preset plays and is scored by the first one's programs: a sweep of two
    # presets traces about as many programs as the sweep of one, where programs of its own
    # would double the count (measured 36-37 against 36: a small eager op or two may be
    # traced again, depending on what ran before). Counted, not timed: compile seconds
    # depend on the machine's load and on the run's compile cache.
    two = traces() - before
    jax.clear_caches()
    before = traces()
    run_edge_sweep_job(*args, sweep[:1], 4)
    one = traces() - before
    assert 0 < two < 1.25 * one, (two, one)
