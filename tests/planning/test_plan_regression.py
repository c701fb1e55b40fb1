"""The Eq. 2 planner decides as it did before it was optimised (issue 12).

`plan_regression.npz` holds, for a few games of 6 players and 4 goals, every robot
action, target and the objective value of each of the 5 candidate actions over 40 game
steps, for both task kinds and the paper's target rules (and the influential ablation),
with the shipped 3p model (k = 20, downsample 10) and a tiny model (k = 7, downsample 3:
a horizon that is not a multiple of the down-sampling, so 2 or 3 observations are
predicted). It was recorded by the planner of commit 3ab6b76 (every pair of every
candidate advanced, `streaming.step_variants` on all k raw steps):

    PYTHONPATH=. python tests/planning/test_plan_regression.py --record
"""

from __future__ import annotations

import sys
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from tiny_model import tiny_params

from lfg.game.config import GameConfig
from lfg.game.core import step
from lfg.game.task import draw_games
from lfg.humans.task import TaskHumans
from lfg.model.checkpoint import load_model
from lfg.models import shipped_model_path
from lfg.planning.lfg_policy import lfg_pursuer

FIXTURE = Path(__file__).with_name("plan_regression.npz")
N_GAMES, N_STEPS = 6, 40
# name -> (target, extra planner settings)
VARIANTS = {
    "closest": ("closest", {}),
    "influential": ("influential", {}),
    "influential_ablation": ("influential", {"flat": 0.0, "no_followers": "closest"}),
}
MODELS = {"3p": 20, "tiny": 7}  # model -> horizon k


def _params(name: str):
    if name == "3p":
        return load_model(shipped_model_path("3p")).params
    return tiny_params(seed=2, downsample=3)


@eqx.filter_jit
def _play(pol, state0, task, key, config):
    """(actions (T, G), targets (T, G), values (T, 5, G)) of T planner steps."""
    humans = TaskHumans()
    rs = pol.init(None, state0, config, task)
    hs = humans.init(key, state0, config)

    def one(carry, k):
        state, hs, rs = carry
        a, hs = humans.act(k, hs, state, config)
        ra, rs = pol.act(None, rs, state, config)
        # The values the decision was taken on: rs holds the updated graph and target.
        pos = jnp.moveaxis(state.agent_pos, -1, 0)
        alive = jnp.moveaxis(state.goal_alive, -1, 0)
        value = pol.action_values(rs, pos, alive, rs.target, config)
        state = step(state, jnp.concatenate([a, ra[None]]), config)
        return (state, hs, rs), (ra, rs.target, value)

    _, out = jax.lax.scan(one, (state0, hs, rs), jax.random.split(key, N_STEPS))
    return out


def play_all(model: str, kind: str) -> dict[str, np.ndarray]:
    """Every variant's play of one model and task kind, keyed `model/kind/variant/what`."""
    params = _params(model)
    config = GameConfig.for_task(6, 4)
    seed = 11 if kind == "adversarial" else 12
    state0, task, key = draw_games(jax.random.key(seed), config, kind, N_GAMES)
    out = {}
    for name, (target, kw) in VARIANTS.items():
        pol = lfg_pursuer(params, target, kind, horizon=MODELS[model], **kw)
        acts, targets, values = _play(pol, state0, task, key, config)
        for what, x in (("actions", acts), ("targets", targets), ("values", values)):
            out[f"{model}/{kind}/{name}/{what}"] = np.asarray(x)
    return out


@pytest.mark.parametrize("kind", ["adversarial", "cooperative"])
@pytest.mark.parametrize("model", list(MODELS))
def test_planner_decides_as_recorded(model, kind):
    want = np.load(FIXTURE)
    got = play_all(model, kind)
    for key, x in got.items():
        if key.endswith("values"):
            # Recorded on AVX-512; other instruction sets sum in other orders (up to 2.1e-6
            # measured under AVX2 and SSE4.2, docs/testing.md): ten times that. The decisions
            # taken on these values were equal on every instruction set, and stay exact.
            np.testing.assert_allclose(x, want[key], rtol=0, atol=2e-5, err_msg=key)
        else:
            np.testing.assert_array_equal(x, want[key], err_msg=key)
    # The recording is not degenerate: actions vary and some decisions are not chases.
    acts = np.concatenate([want[k].ravel() for k in got if k.endswith("actions")])
    assert len(np.unique(acts)) == 5


if __name__ == "__main__" and "--record" in sys.argv:
    rec = {}
    for m in MODELS:
        for k in ("adversarial", "cooperative"):
            rec.update(play_all(m, k))
    np.savez_compressed(FIXTURE, **rec)
    print(f"wrote {FIXTURE}: {len(rec)} arrays")
