"""The closed-loop lead macro, the planner that may choose it, and `lead_from_ahead`."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from tiny_model import tiny_params

from lfg.errors import LfgError
from lfg.experiments.edge import edge_config
from lfg.game.actions import DOWN, RIGHT, STAY, UP
from lfg.game.config import GameConfig
from lfg.game.core import reset_batch
from lfg.game.rollout import play
from lfg.humans.presets import edge_humans, load_humans
from lfg.planning.plan_lead import LEAD, LeadMacro, lead_point
from lfg.planning.plan_policy import ADVERSARIAL_PLAN, EDGE_PLAN, quorum_distance
from lfg.planning.plan_predict import predict_responses
from lfg.planning.plan_search import macro_actions, macro_sequences
from lfg.planning.registry import make_policy, policy_names
from lfg.planning.task import TaskSpec


def test_every_segment_gains_one_lead_row():
    rows = macro_actions("dash", 4, lead=True)
    assert rows.shape == (6, 4) and (rows[-1] == LEAD).all() and (rows[:-1] != LEAD).all()
    seqs = np.asarray(macro_sequences((2, 3), ("dash", "dash"), lead=True))
    assert seqs.shape == (36, 5)
    assert ((seqs[:, :2] == LEAD).all(1) & (seqs[:, 2:] == LEAD).all(1)).sum() == 1


def _lead_action(robot, goals, alive, t, turn=1.2):
    """Target at (100, 100) walking right."""
    g = len(robot)
    return np.asarray(
        LeadMacro(turn=turn).action(
            jnp.asarray(robot, jnp.float32),
            jnp.full((g, 2), 100.0),
            jnp.tile(jnp.array([[1.0, 0.0]]), (g, 1)),
            jnp.asarray(goals, jnp.float32),
            jnp.asarray(alive),
            jnp.asarray(t),
        )
    )


def test_lead_macro_dashes_ahead_then_walks_turned_away_from_the_nearest_live_goal():
    up_goal = [[200.0, 150.0], [200.0, 45.0]]  # the nearer one is up-right of the target
    # Far behind the aim point (112, 100): dash towards it, at any step.
    assert _lead_action([[50.0, 100.0]], [up_goal], [[True, True]], 3).tolist() == [RIGHT]
    # At the aim point: walk once every 5 steps, turned away from the goal above: down.
    at = [[112.0, 100.0]]
    assert _lead_action(at, [up_goal], [[True, True]], 10).tolist() == [DOWN]
    assert _lead_action(at, [up_goal], [[True, True]], 11).tolist() == [STAY]
    # With that goal captured, the nearest live goal is below: walk up, away from it.
    assert _lead_action(at, [up_goal], [[False, True]], 10).tolist() == [UP]


def test_the_prediction_plays_the_lead_macro_per_game():
    c = GameConfig.for_task(2, 1)
    macro = LeadMacro()
    # Two games: the robot behind the human, and already at its aim point.
    pos = jnp.array([[[100.0, 100.0], [60.0, 100.0]], [[100.0, 100.0], [112.0, 100.0]]])
    vel = jnp.array([[[1.0, 0.0], [0.0, 0.0]]] * 2)
    leader, goal = jnp.array([[2, -1]] * 2), jnp.array([[0, -1]] * 2)
    goal_pos, alive = jnp.array([[[400.0, 300.0]]] * 2), jnp.ones((2, 1), bool)
    seq = jnp.full((1, 10), LEAD, jnp.int32)
    path = np.asarray(
        predict_responses(
            pos, vel, leader, goal, goal_pos, alive, seq, c, leading=macro,
            target=jnp.zeros(2, jnp.int32), t=1,
        )
    )  # fmt: skip
    robot = np.concatenate([np.asarray(pos)[None, :, 1], path[:, 0, :, 1]])  # (11, G, 2)
    steps = np.abs(np.diff(robot, axis=0)).sum(-1)  # (10, G)
    assert steps[0, 0] == 5.0  # far: it dashes
    # At the aim point it walks on the game clock (t = 1: steps 4 and 9 are t = 5, 10).
    assert steps[:, 1].tolist() == [0, 0, 0, 0, 5, 0, 0, 0, 0, 5]
    with pytest.raises(LfgError, match="target"):
        predict_responses(pos, vel, leader, goal, goal_pos, alive, seq, c, leading=macro)


def test_the_edge_planner_defaults_and_their_overrides():
    pol = make_policy("LFG_plan_edge", "edge", tiny_params())
    assert (pol.horizon, pol.segments, pol.leading) == (40, (10, 30), EDGE_PLAN["leading"])
    assert pol.sequences.shape == (36, 40)
    # A given horizon replaces the edge shape; the lead macro stays unless turned off.
    short = make_policy("LFG_plan_edge", "edge", tiny_params(), horizon=10)
    assert (short.horizon, short.segments, short.sequences.shape) == (10, (), (6, 10))
    assert make_policy("LFG_plan_edge", "edge", tiny_params(), leading=None).leading is None
    assert make_policy("LFG_plan_closest", "cooperative", tiny_params()).leading is None
    with pytest.raises(LfgError, match="leading"):
        make_policy("LFG_plan_edge", "edge", tiny_params(), leading={"distanse": 3})


def test_the_adversarial_planner_defaults_and_their_overrides():
    pol = make_policy("LFG_plan_closest", "adversarial", tiny_params(), horizon=4)
    assert (pol.leading, pol.fallback, pol.quorum_weight) == (
        ADVERSARIAL_PLAN["leading"],
        "lead",
        ADVERSARIAL_PLAN["quorum_weight"],
    )
    assert pol.sequences.shape == (6, 4)  # the 5 held actions and the lead macro
    # Each setting can be given; without the macro the fallback is the pursuit again.
    off = make_policy("LFG_plan_closest", "adversarial", tiny_params(), horizon=4, leading=None)
    assert (off.leading, off.fallback, off.sequences.shape) == (None, "pursue", (5, 4))
    assert (
        make_policy(
            "LFG_plan_closest", "adversarial", tiny_params(), horizon=4, quorum_weight=0.0
        ).quorum_weight
        == 0.0
    )
    with pytest.raises(LfgError, match="fallback"):
        make_policy("LFG_plan_closest", "adversarial", tiny_params(), horizon=4, fallback="run")
    with pytest.raises(LfgError, match="fallback.*needs the lead macro"):
        make_policy("LFG_plan_closest", "adversarial", tiny_params(), leading=None, fallback="lead")
    with pytest.raises(LfgError, match="fallback.*needs the lead macro"):
        make_policy("LFG_plan_closest", "cooperative", tiny_params(), horizon=4, fallback="lead")


def test_quorum_distance_matches_a_numpy_reference():
    rng = np.random.default_rng(3)
    humans = rng.uniform(0, 100, (2, 3, 4, 2)).astype(np.float32)  # (S, G, H, 2)
    goals = rng.uniform(0, 100, (3, 2, 2)).astype(np.float32)  # (G, M, 2)
    alive = np.array([[True, True], [True, False], [False, False]])
    got = np.asarray(quorum_distance(jnp.asarray(humans), jnp.asarray(goals), alive, 2))
    want = np.zeros((2, 3))
    for s in range(2):
        for g in range(3):
            best = 1e3
            for m in range(2):
                if alive[g, m]:
                    d = sorted(np.hypot(*(humans[s, g] - goals[g, m]).T))
                    best = min(best, d[1])  # the second nearest: two humans needed
            want[s, g] = best
    np.testing.assert_allclose(got, want, rtol=1e-5)


def test_lead_macro_given_a_point_turns_towards_it_by_at_most_its_turn():
    def walk(toward, turn):
        # At the aim point (112, 100) ahead of a target at (100, 100) walking right, at a
        # walking step: the action is the walk's axis.
        out = LeadMacro(turn=turn).action(
            jnp.array([[112.0, 100.0]]),
            jnp.array([[100.0, 100.0]]),
            jnp.array([[1.0, 0.0]]),
            jnp.array([[[100.0, 400.0]]]),  # the nearest goal, above, is ignored
            jnp.array([[True]]),
            jnp.asarray(10),
            toward=jnp.asarray([toward], jnp.float32),
        )
        return int(out[0])

    # A point below and far right: turned down by its angle, 0.3 rad, so still right.
    assert walk([1100.0, -209.4], 1.0) == RIGHT
    # Straight below (angle -pi/2): at most `turn`. 0.5 rad keeps right; 1.0 rad goes down.
    assert walk([100.0, 0.0], 0.5) == RIGHT
    assert walk([100.0, 0.0], 1.0) == DOWN
    # Straight above with a wide turn: up (the nearest goal, also above, would turn it down).
    assert walk([100.0, 300.0], 1.2) == UP


def _edge_games(policy, n=4, steps=300):
    preset = load_humans(None)
    config = preset.game(edge_config(2, steps))
    k_reset, k_play = jax.random.split(jax.random.key(5))
    state = reset_batch(k_reset, config, n)
    task = TaskSpec("edge", jnp.full((n,), -1, jnp.int32), jnp.zeros((n,), jnp.int32))
    return play(k_play, state, config, edge_humans(preset), policy, task=task), config


def test_lead_from_ahead_is_followed_and_a_random_robot_is_not():
    assert "lead_from_ahead" in policy_names("edge")
    led, config = _edge_games(make_policy("lead_from_ahead", "edge"))
    rand, _ = _edge_games(make_policy("random", "edge"))
    # The simulator's ground truth: the human's leader is the robot.
    share = lambda tr: float((np.asarray(tr.leader)[:, 0] == config.robot_index).mean())  # noqa: E731
    assert share(led) > 0.3 and share(rand) < 0.05, (share(led), share(rand))


def _cell_games(kind, n, m, games, seed, steps):
    """A cell's start states, task, play key, default humans and their game settings."""
    from lfg.experiments.tasks import CellSpec, initial_conditions

    cell = CellSpec(kind, n, m, games, seed, steps)
    state, task, key = initial_conditions(cell)
    preset = load_humans(None)
    return state, task, key, preset, preset.game(cell.config())


def test_lead_from_ahead_leads_the_nearest_human_in_the_adversarial_task():
    assert "lead_from_ahead" in policy_names("adversarial")
    state, task, key, preset, config = _cell_games("adversarial", 4, 2, 6, 11, 200)
    pol = make_policy("lead_from_ahead", "adversarial")
    rs = pol.init(key, state, config, task)
    assert (np.asarray(rs.given) == -1).all()  # no task's human: the nearest, every step
    led = play(key, state, config, preset.humans, pol, task=task)
    rand = play(key, state, config, preset.humans, make_policy("random", "adversarial"), task=task)
    # The simulator's ground truth: how often some human follows the robot.
    share = lambda tr: float((np.asarray(tr.leader) == config.robot_index).any(1).mean())  # noqa: E731
    assert share(led) > 0.2 and share(rand) < 0.05, (share(led), share(rand))


def test_lead_from_ahead_guides_towards_g_star_in_the_cooperative_task():
    assert "lead_from_ahead" in policy_names("cooperative")
    state, task, key, preset, config = _cell_games("cooperative", 4, 3, 4, 12, 60)
    pol = make_policy("lead_from_ahead", "cooperative")
    goal_pos = jnp.moveaxis(state.goal_pos, -1, 0)
    want = goal_pos[jnp.arange(4), task.optimal_goal]
    np.testing.assert_array_equal(np.asarray(lead_point(task, goal_pos)), np.asarray(want))
    # Not a cooperative task: no goal to lead to, so it leads off the nearest goal.
    edge = TaskSpec("edge", jnp.full((4,), -1, jnp.int32), jnp.zeros((4,), jnp.int32))
    assert lead_point(edge, goal_pos) is None
    # The same games told another kind of task: it leads off the nearest goal instead.
    guided = play(key, state, config, preset.humans, pol, task=task)
    off = TaskSpec("adversarial", task.optimal_goal, task.target_human)
    away = play(key, state, config, preset.humans, pol, task=off)
    assert not np.array_equal(np.asarray(guided.action), np.asarray(away.action))


def test_plan_eval_names_a_bad_preset_or_cell_and_exits_2(capsys):
    from lfg.experiments.plan_eval import main

    assert main(["--cells", "--humans", "nosuch"]) == 2
    assert "humans" in capsys.readouterr().out
    assert main(["--cells", "adversarial:4", "--edge-tasks", "0"]) == 2
    assert "cells" in capsys.readouterr().out


@pytest.mark.parametrize("kind", ["adversarial", "cooperative"])
def test_a_planner_that_always_falls_back_to_the_macro_plays_lead_from_ahead(kind):
    # With the objective always "flat" the planner plays its fallback, the lead macro, on
    # the nearest human: lead_from_ahead's robot. Cooperative: both lead towards g*.
    state, task, key, preset, config = _cell_games(kind, 4, 3, 3, 17, 40)
    settings = {"leading": True, "fallback": "lead", "flat": 1e9}
    plan = make_policy("LFG_plan_closest", kind, tiny_params(), **settings)
    lead = make_policy("lead_from_ahead", kind)
    a = play(key, state, config, preset.humans, plan, task=task)
    b = play(key, state, config, preset.humans, lead, task=task)
    np.testing.assert_array_equal(np.asarray(a.action), np.asarray(b.action))
