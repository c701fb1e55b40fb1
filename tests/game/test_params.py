"""Settings as traced parameters: one compile per structure, batches of settings (issue 24)."""

from dataclasses import replace

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.game import GameConfig
from lfg.game.core import reset_batch
from lfg.game.params import is_zero, stack_settings, structure, traced
from lfg.game.rollout import play, play_chunk, play_start, play_sweep
from lfg.humans.follow import FollowRule
from lfg.humans.presets import PRESETS
from lfg.humans.targets import SocialTarget
from lfg.humans.task import TaskHumans

CFG = GameConfig(n_humans=3, n_goals=2, max_steps=120)


def _humans(**kw) -> TaskHumans:
    return replace(PRESETS["default"]().humans, **kw)


def test_the_parameters_are_the_float_fields_and_the_rest_is_structure():
    rule = FollowRule()
    leaves = jax.tree.leaves(rule)
    floats = [f for f, t in rule.__dataclass_fields__.items() if t.type.startswith("float")]
    assert leaves == [getattr(rule, f) for f in floats]
    # Counts and switches are structure: another value is another tree.
    assert structure(replace(rule, patience=10)) != structure(rule)
    assert structure(replace(rule, enabled=False)) != structure(rule)
    # A None parameter turns its rule off: structure too.
    assert structure(replace(rule, approach_cos=None)) != structure(rule)
    assert structure(replace(rule, range=40.0)) == structure(rule)
    h = _humans()
    assert structure(_humans(follow_goal_share=0.3)) == structure(h)
    assert structure(_humans(patient_when_joined=False)) != structure(h)
    # Unflattening gives the same settings back.
    assert jax.tree.unflatten(structure(h), jax.tree.leaves(h)) == h


def test_traced_settings_are_float32_arrays_and_other_models_come_back_as_they_are():
    h = traced(_humans())
    assert all(isinstance(x, jax.Array) and x.dtype == jnp.float32 for x in jax.tree.leaves(h))
    assert h.noise.kind == "none" and h.lane_period == 1  # structure stays plain
    other = PRESETS["default"]().assigned()
    assert traced(other) is other
    assert traced(None) is None
    assert is_zero(0.0) and is_zero(0) and not is_zero(jnp.float32(0.0)) and not is_zero(0.1)


def test_named_parameter_fields_are_the_leaves_and_unknown_names_are_refused():
    from dataclasses import dataclass

    from lfg.game.params import settings_pytree

    @settings_pytree(params=("seed",))
    @dataclass(frozen=True)
    class Seeded:
        seed: int = 3
        every: int = 10
        gain: float = 0.5  # not named: structure here

    assert jax.tree.leaves(Seeded()) == [3]
    assert structure(Seeded(seed=4)) == structure(Seeded())
    assert structure(Seeded(gain=0.7)) != structure(Seeded())
    assert traced(Seeded()).seed.dtype == jnp.float32 and traced(Seeded()).every == 10
    with pytest.raises(LfgError) as e:

        @settings_pytree(params=("seed", "speed"))
        @dataclass(frozen=True)
        class Bad:
            seed: int = 0

    assert e.value.field == "params" and "speed" in str(e.value)


def test_one_compile_serves_every_value_of_a_structure():
    state = reset_batch(jax.random.key(0), CFG, 4)

    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def act(humans, key):
        hstate = humans.init(key, state, CFG)
        return humans.act(key, hstate, state, CFG)[0]

    key = jax.random.key(1)
    for share, hysteresis, weight in ((0.5, 20.0, 100.0), (0.25, 60.0, 0.0), (0.75, 5.0, 300.0)):
        rule = replace(_humans().target_rule, hysteresis=hysteresis, leader_weight=weight)
        act(traced(_humans(follow_goal_share=share, target_rule=rule)), key)
    with pytest.raises(RuntimeError, match="traced"):  # another structure: another program
        act(traced(_humans(patient_when_joined=False)), key)


@pytest.mark.parametrize("name", ["default", "noisy", "paper-literal"])
def test_traced_humans_play_the_games_of_compiled_in_constants(name):
    # A traced number rounds differently from a constant; the games agree but for rare
    # near-ties (measured: every action of 32 games of each preset the same).
    preset = PRESETS[name]()
    cfg = preset.game(CFG)
    state = reset_batch(jax.random.key(2), cfg, 16)
    key = jax.random.key(3)
    final = play(key, state, cfg, preset.humans).final  # `play` traces the numbers itself
    start = play_start(key, state, cfg, preset.humans)
    const = play_chunk(
        start.key, state, start.hstate, None, preset.humans, None, cfg, cfg.max_steps
    )[1]  # the humans' numbers compiled in
    same = (np.asarray(final.t) == np.asarray(const.t)) & (
        np.asarray(final.first_captured) == np.asarray(const.first_captured)
    )
    assert same.sum() >= 12, same


def test_a_stack_of_settings_of_one_structure_vmaps_as_each_alone():
    state = reset_batch(jax.random.key(4), CFG, 8)
    key = jax.random.key(5)
    points = [_humans(follow_goal_share=v) for v in (0.25, 0.5, 0.75)]
    points.append(_humans(target_rule=SocialTarget(hysteresis=60.0)))
    stack = stack_settings(points)
    assert jax.tree.leaves(stack)[0].shape == (4,)

    def act(humans):
        hstate = humans.init(key, state, CFG)
        return humans.act(key, hstate, state, CFG)[0]

    together = eqx.filter_jit(jax.vmap(act))(stack)
    alone = jnp.stack([eqx.filter_jit(act)(traced(p)) for p in points])
    assert together.shape == (4, CFG.n_humans, 8)
    assert np.mean(np.asarray(together == alone)) > 0.95


def test_settings_of_other_structures_do_not_stack():
    with pytest.raises(LfgError, match="settings.*structure"):
        stack_settings([_humans(), _humans(patient_when_joined=False)])
    with pytest.raises(LfgError, match="settings"):
        stack_settings([])


def test_a_sweep_plays_each_setting_as_play_does_in_one_program():
    state = reset_batch(jax.random.key(6), CFG, 8)
    key = jax.random.key(7)
    points = [_humans(follow_goal_share=0.25), _humans(theta_goal=0.9, theta_crowd=0.1)]
    finals = play_sweep(key, state, CFG, stack_settings(points), chunk=60)
    assert finals.t.shape == (2, 8)
    for k, p in enumerate(points):
        alone = play(key, state, CFG, p, chunk=60).final
        same = (np.asarray(finals.t[k]) == np.asarray(alone.t)) & (
            np.asarray(finals.first_captured[k]) == np.asarray(alone.first_captured)
        )
        assert same.sum() >= 6, (k, same)
    with pytest.raises(LfgError, match="humans.*stack_settings"):
        play_sweep(key, state, CFG, points[0])


def test_the_games_settings_are_parameters_and_a_body_radius_of_0_is_structure():
    assert jax.tree.leaves(CFG) == [500.0, 1.0, 5.0, 20.0, 3.0, 40.0, 20.0]
    assert structure(replace(CFG, body_radius=6.0, canvas=300.0)) == structure(CFG)
    # Counts and rules are structure; so is bodies off (their code is not compiled in).
    for other in (replace(CFG, n_goals=3), replace(CFG, end_on="all"), replace(CFG, max_steps=9)):
        assert structure(other) != structure(CFG)
    off = replace(CFG, body_radius=0.0)
    assert structure(off) != structure(CFG) and 0.0 not in jax.tree.leaves(off)
    assert jax.tree.unflatten(structure(off), jax.tree.leaves(off)) == off
    from lfg.game.bodies import has_bodies

    assert has_bodies(CFG) and not has_bodies(off) and has_bodies(traced(CFG))
    with pytest.raises(LfgError, match="body_radius|settings"):
        stack_settings([CFG, off])


def test_a_switch_must_be_a_parameter():
    from dataclasses import dataclass

    from lfg.game.params import settings_pytree

    with pytest.raises(LfgError) as e:

        @settings_pytree(switches=("count",))
        @dataclass(frozen=True)
        class Bad:
            count: int = 0

    assert e.value.field == "switches" and "count" in str(e.value)


def test_one_compiled_step_serves_every_body_radius_and_plays_the_compiled_in_games():
    from lfg.game.core import step

    state = reset_batch(jax.random.key(8), CFG, 6)
    acts = jax.random.randint(jax.random.key(9), (CFG.n_agents, 6), 0, 5)

    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def traced_step(config):
        return step(state, acts, config)

    for r in (1.5, 3.0, 6.0):
        cfg = replace(CFG, body_radius=r)
        got = traced_step(traced(cfg))
        want = step(state, acts, cfg)  # the radius compiled in
        np.testing.assert_array_equal(np.asarray(got.agent_pos), np.asarray(want.agent_pos))
    with pytest.raises(RuntimeError, match="traced"):  # bodies off: another program
        traced_step(traced(replace(CFG, body_radius=0.0)))


def test_a_sweep_over_body_radii_plays_each_game_as_play_does():
    state = reset_batch(jax.random.key(10), CFG, 6)
    key = jax.random.key(11)
    h = _humans()
    configs = [replace(CFG, body_radius=r) for r in (1.5, 6.0)]
    finals = play_sweep(key, state, stack_settings(configs), stack_settings([h, h]), chunk=60)
    for k, cfg in enumerate(configs):
        alone = play(key, state, cfg, h, chunk=60).final
        same = (np.asarray(finals.t[k]) == np.asarray(alone.t)) & (
            np.asarray(finals.first_captured[k]) == np.asarray(alone.first_captured)
        )
        assert same.sum() >= 5, (k, same)
    with pytest.raises(LfgError, match="config"):
        play_sweep(key, state, stack_settings(configs * 2), stack_settings([h, h]))
