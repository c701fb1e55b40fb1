"""The batched simulator reproduces recorded rollouts exactly (the paper's numbers hang on it).

`sim_regression.npz` holds, for fixed seeds, rollouts of 64 games x 300 steps made with the
simulator as it was before its speed-up (issue 12): every action, every game's length and
final positions, and a SHA-256 of the whole leader and capture history. A faster step or
human model must reproduce the actions, lengths and histories exactly (integers, equal on
every instruction set measured: AVX-512, AVX2, AVX, SSE4.2) and the final positions to
float tolerance (the body rule's fractional moves round differently per instruction set:
up to 3.1e-5 measured, one float32 ulp at 256). On a mismatch the test says how many
actions differ and where the first one is.

Regenerate only for an intended change of behaviour (`=digests` rewrites the history
digests alone, keeping the recorded actions, lengths and positions):
    LFG_REGEN_SIM_REFERENCE=1 python -m pytest tests/game/test_sim_regression.py
    LFG_REGEN_SIM_REFERENCE=digests python -m pytest tests/game/test_sim_regression.py
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path

import jax
import numpy as np
import pytest

from lfg.bench.sim import _run
from lfg.game.config import GameConfig
from lfg.game.core import reset_batch
from lfg.game.rollout import play
from lfg.humans.assigned import AssignedLeaderHumans, AssignedState
from lfg.humans.leaders import sample_leaders
from lfg.humans.noise import NoiseConfig
from lfg.humans.presets import load_humans
from lfg.humans.task import TaskHumans
from lfg.planning.policy import RandomRobot

REFERENCE = Path(__file__).with_name("sim_regression.npz")
N_GAMES = 64
N_STEPS = 300


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a))
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _cases():
    """name -> (config, humans, robot): the simulator settings the paper's numbers use."""
    base = GameConfig(n_humans=6, n_goals=4, max_steps=N_STEPS)
    literal = load_humans("paper-literal")
    return {
        # `lfg bench sim`'s setting and the data sets' default humans.
        "default": (base, AssignedLeaderHumans(), None),
        "paper_literal": (literal.game(base), literal.assigned(), None),
        "epsilon_noise": (base, AssignedLeaderHumans(noise=NoiseConfig("epsilon", 0.1)), None),
        "boltzmann_noise": (
            GameConfig(n_humans=4, n_goals=3, max_steps=N_STEPS),
            AssignedLeaderHumans(noise=NoiseConfig("boltzmann", 0.3)),
            None,
        ),
        # Task humans with a random robot (speed 5): the robot experiments' simulator.
        "robot_task": (GameConfig.for_task(5, 3, max_steps=N_STEPS), TaskHumans(), RandomRobot()),
    }


def _rollout(name: str, seed: int) -> dict[str, np.ndarray]:
    config, humans, robot = _cases()[name]
    state = reset_batch(jax.random.key(seed), config, N_GAMES)
    tr = play(jax.random.key(seed + 1), state, config, humans, robot=robot)
    action = np.asarray(tr.action).astype(np.int8)
    return {
        "action": action,
        "length": np.asarray(tr.length),
        "final_pos": np.asarray(tr.final.agent_pos),
        "digest": np.asarray(_digest(tr.leader, tr.goal_alive, tr.final.t)),
    }


def test_the_bench_loop_plays_the_rollouts_games():
    """`lfg bench sim`'s loop (`lfg.bench.sim._run`) is `play` with the humans' memory."""
    config = GameConfig(n_humans=6, n_goals=4, max_steps=10**9)
    key = jax.random.key(3)
    state = reset_batch(key, config, N_GAMES)
    hstate = AssignedState(sample_leaders(jax.random.fold_in(key, 1), 6, 4, N_GAMES))
    humans = AssignedLeaderHumans()
    final, live = _run(jax.random.split(key, 3)[2], state, hstate, humans, config, N_STEPS)
    # `play` stops at max_steps; the positions after N_STEPS steps do not depend on it.
    tr = play(key, state, dataclasses.replace(config, max_steps=N_STEPS), humans, hstate=hstate)
    np.testing.assert_array_equal(np.asarray(final.agent_pos), np.asarray(tr.final.agent_pos))
    assert int(live) == int((np.asarray(tr.length) - 1).sum())


def _all() -> dict[str, np.ndarray]:
    out = {}
    for i, name in enumerate(_cases()):
        for k, v in _rollout(name, seed=10 * i).items():
            out[f"{name}/{k}"] = v
    return out


@pytest.fixture(scope="module")
def reference():
    regen = os.environ.get("LFG_REGEN_SIM_REFERENCE", "")
    if regen == "digests":
        with np.load(REFERENCE) as f:
            kept = dict(f)
        new = _all()
        kept.update({k: v for k, v in new.items() if k.endswith("/digest")})
        np.savez_compressed(REFERENCE, **kept)
    elif regen not in ("", "0"):
        np.savez_compressed(REFERENCE, **_all())
    with np.load(REFERENCE) as f:
        return dict(f)


def _compare(prefix: str, got: dict[str, np.ndarray], reference) -> None:
    if "action" in got:
        want = reference[f"{prefix}/action"]
        diff = got["action"] != want
        if diff.any():
            t, a, b = np.argwhere(diff)[0]
            pytest.fail(
                f"{prefix}: {int(diff.sum())} of {diff.size} recorded actions differ; the first "
                f"at step {t}, agent {a}, game {b}: {got['action'][t, a, b]} != {want[t, a, b]}"
            )
    for k, v in got.items():
        want = reference[f"{prefix}/{k}"]
        if k == "final_pos":
            # Ten times the spread measured between instruction sets (module docstring).
            np.testing.assert_allclose(v, want, rtol=0, atol=3e-4, err_msg=f"{prefix}/{k}")
        else:
            np.testing.assert_array_equal(v, want, err_msg=f"{prefix}/{k}")


@pytest.mark.parametrize("name", list(_cases()))
def test_rollouts_match_the_recorded_ones_exactly(name, reference):
    seed = 10 * list(_cases()).index(name)
    _compare(name, _rollout(name, seed), reference)
