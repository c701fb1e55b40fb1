"""The robot experiments give the same numbers as before the speed work (issue 12).

The per-game results below were recorded with commit 3ab6b76 (before the reproduction was
queued across sections, and before the compile cache); the played cells must match them
exactly, and a compile cache (cold or warm) changes nothing. (The cooperative planner's
decisions are held to recorded ones by tests/planning/test_plan_regression.py.)
"""

import multiprocessing

import pytest

from lfg.experiments.compile_cache import backend_opt_level, compile_cache
from lfg.experiments.tasks import run_cell_job
from lfg.models import shipped_model_path

# "kind:n:m:policy" -> (game_time per game, first captured goal per game); 4 games, seed 7,
# 300 steps, horizon 20, the shipped 3p model, the default humans.
RECORDED = {
    "adversarial:3:2:LFG_closest_pursuer": ([135, 103, 24, 160], [0, 0, 0, 1]),
    "adversarial:3:2:LFG_influential_pursuer": ([135, 106, 24, 158], [0, 0, 0, 1]),
    "adversarial:3:2:random": ([135, 107, 24, 160], [0, 0, 0, 1]),
    "adversarial:3:2:to_one_pursuer": ([133, 104, 24, 157], [0, 0, 0, 1]),
    "adversarial:3:2:to_farthest_goal": ([133, 104, 24, 157], [0, 0, 0, 1]),
}

JOBS = (
    ("adversarial", 3, 2, ("LFG_closest_pursuer", "LFG_influential_pursuer")),
    ("adversarial", 3, 2, ("random", "to_one_pursuer", "to_farthest_goal")),
)


def _play(kind, n, m, pols):
    path = str(shipped_model_path("3p"))
    got = run_cell_job(kind, n, m, 4, 7, [(p, None) for p in pols], path, 20, 300, None)
    return {
        f"{kind}:{n}:{m}:{p}": (r["game_time"], r["captured"])
        for p, r in zip(pols, got, strict=True)
    }


def _assert_recorded(played):
    for key, value in played.items():
        assert value == (list(RECORDED[key][0]), list(RECORDED[key][1])), key


@pytest.mark.parametrize("job", JOBS, ids=lambda j: f"{j[0]}:{j[1]}:{j[2]}:{j[3][0]}")
def test_a_cell_plays_the_recorded_games(job):
    _assert_recorded(_play(*job))


def test_the_compile_cache_changes_no_result(tmp_path):
    job = JOBS[1]
    with compile_cache(tmp_path / "xla"):
        cold = _play(*job)  # the job clears JAX's in-memory caches when it ends
        assert any((tmp_path / "xla").iterdir()), "nothing was cached"
        warm = _play(*job)
    assert cold == warm
    _assert_recorded(warm)


def test_the_reproductions_opt_level_changes_no_result():
    # XLA reads the level when a process starts it, so the job runs in a fresh worker, as
    # `lfg reproduce`'s jobs do.
    ctx = multiprocessing.get_context("spawn")
    with backend_opt_level(1), ctx.Pool(1) as pool:
        flags, played = pool.apply(_play_with_flags, JOBS[0])
    assert "--xla_backend_optimization_level=1" in flags.split()
    _assert_recorded(played)


def _play_with_flags(*job):
    import os

    return os.environ.get("XLA_FLAGS", ""), _play(*job)
