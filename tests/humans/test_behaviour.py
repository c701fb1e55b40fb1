"""What a simulated human does, pinned down before any robot table is rerun (issue 9).

Each test states a behaviour of the `default` human model in a situation whose right answer
does not depend on the tables: a chased human still gets home, an obstacle costs a small
detour, only an agent walking on ahead can lead, assigned teams capture, and the things the
robot tables rest on (random and stay robots' game times) do not move.
"""

import jax
import jax.numpy as jnp
import numpy as np

from lfg.experiments.tasks import CellSpec, initial_conditions
from lfg.game.config import GameConfig
from lfg.game.core import RIGHT, make_state, reset_batch
from lfg.game.rollout import play
from lfg.humans import AssignedState
from lfg.humans.follow import NONE, FollowRule, init_follow, update_follow
from lfg.humans.presets import load_humans
from lfg.planning.baselines import ToOnePlayer
from lfg.planning.policy import RandomRobot, StayRobot

DEFAULT = load_humans("default")


def one_game(state):
    return jax.tree.map(lambda a: a[..., None], state)


def test_a_lone_human_chased_by_to_one_pursuer_gets_home_at_most_1_5_times_later():
    c = DEFAULT.game(GameConfig.for_task(2, 1))
    s = reset_batch(jax.random.key(0), c, 32)
    chased = play(jax.random.key(1), s, c, DEFAULT.humans, ToOnePlayer()).final
    free = play(jax.random.key(1), s, c, DEFAULT.humans, StayRobot()).final
    assert (np.asarray(chased.first_captured) == 0).all()
    assert (np.asarray(free.first_captured) == 0).all()
    assert np.asarray(chased.t).mean() <= 1.5 * np.asarray(free.t).mean()


def test_a_static_robot_on_the_straight_path_costs_at_most_two_radii_plus_gamma0():
    c = DEFAULT.game(GameConfig.for_task(2, 1))
    straight = 300 - c.capture_radius  # from x = 100 to within capture range of x = 400
    budget = 2 * c.body_radius + DEFAULT.humans.field.gamma0
    for robot_y in (250.0, 250.5, 251.0, 253.0, 246.0):
        s = one_game(make_state([[100, 250], [250, robot_y]], [[400, 250]], c))
        final = play(jax.random.key(0), s, c, DEFAULT.humans, StayRobot()).final
        assert int(final.first_captured[0]) == 0
        assert int(final.t[0]) <= straight + budget + 1, robot_y


def _follow_once(rule, human_heading, other_pos, other_heading):
    """The follow rule's decision for a human at the origin and one other agent."""
    c = GameConfig(n_humans=1, n_goals=1, has_robot=True)
    pos = jnp.array([[0.0, 0.0], other_pos], jnp.float32)
    s = make_state(np.asarray(pos) + 250, [[400, 400]], c)
    heading = jnp.array([human_heading, other_heading], jnp.float32)
    fs = update_follow(rule, init_follow(c, ()), heading, s, c)
    return int(fs.leader[0])


def test_an_approaching_agent_never_becomes_a_leader():
    rule = FollowRule()
    rng = np.random.default_rng(0)
    n_led = 0
    for _ in range(400):
        other = rng.uniform(-40, 40, 2)
        heading_i = rng.normal(size=2)
        heading_j = rng.normal(size=2)
        led = _follow_once(rule, heading_i, other, heading_j) == 1
        n_led += led
        if led:  # a leader is ahead of the human and does not come towards it
            assert heading_j @ other >= 0
            assert heading_i @ other > 0
    assert n_led > 0
    # Head-on: ahead, aligned with nothing, coming straight at the human.
    assert _follow_once(rule, [1.0, 0.0], [20.0, 0.0], [-1.0, 0.0]) == NONE
    # The same agent walking on ahead in the human's direction is followed.
    assert _follow_once(rule, [1.0, 0.0], [20.0, 0.0], [1.0, 0.0]) == 1


class WalkRight:
    """A robot that walks right at 1 unit a step (robot_speed=1)."""

    def init(self, key, state, config, task):
        return None

    def act(self, key, rstate, state, config):
        return jnp.full(state.t.shape, RIGHT, jnp.int32), rstate


def test_an_agent_walking_ahead_towards_a_goal_is_followed_and_a_chaser_is_not():
    c = DEFAULT.game(GameConfig.for_task(2, 1, robot_speed=1.0, max_steps=200))
    s = one_game(make_state([[100, 250], [115, 250]], [[450, 250]], c))
    tr = play(jax.random.key(0), s, c, DEFAULT.humans, WalkRight())
    led = np.asarray(tr.leader)[: int(tr.length[0]), 0, 0] == c.robot_index
    assert led[50:].mean() > 0.8  # once both walk, the human follows the robot
    # A robot that chases the human (from ahead or behind) is never its leader.
    c = DEFAULT.game(GameConfig.for_task(2, 1))
    s = reset_batch(jax.random.key(3), c, 32)
    tr = play(jax.random.key(4), s, c, DEFAULT.humans, ToOnePlayer())
    lead = np.asarray(tr.leader)[:, 0]
    valid = np.arange(lead.shape[0])[:, None] < np.asarray(tr.length)[None]
    assert ((lead == c.robot_index) & valid).sum() <= 0.01 * valid.sum()


def test_assigned_leader_teams_capture_their_goal_in_every_game():
    humans = DEFAULT.assigned()
    for n, lead in ((2, [2, 0]), (3, [3, 0, 1]), (3, [3, 3, 3]), (5, [5, 0, 0, 1, 2])):
        c = DEFAULT.game(GameConfig(n_humans=n, n_goals=1))
        s = reset_batch(jax.random.key(n), c, 64)
        hs = AssignedState(jnp.tile(jnp.array(lead, jnp.int32)[:, None], (1, 64)))
        final = play(jax.random.key(1), s, c, humans, hstate=hs).final
        assert (np.asarray(final.first_captured) == 0).all(), lead


def _times(preset, robot, cell):
    state, task, key = initial_conditions(cell)
    c = preset.game(cell.config())
    return np.asarray(play(key, state, c, preset.humans, robot, task=task).final.t, float)


def test_random_and_stay_robots_game_times_move_less_than_their_confidence_intervals():
    v1 = load_humans("v1")
    cell = CellSpec("adversarial", 4, 2, 50, seed=4242)
    for robot in (RandomRobot(), StayRobot()):
        old, new = _times(v1, robot, cell), _times(DEFAULT, robot, cell)
        half_width = 1.96 * old.std(ddof=1) / np.sqrt(len(old))
        assert abs(new.mean() - old.mean()) <= half_width, type(robot).__name__


def test_a_human_walks_round_an_obstacle_it_meets_head_on():
    c = DEFAULT.game(GameConfig.for_task(2, 1))
    s = one_game(make_state([[100, 250], [106.5, 250]], [[400, 250]], c))
    tr = play(jax.random.key(0), s, c, DEFAULT.humans, StayRobot())
    path = np.asarray(tr.agent_pos)[: int(tr.length[0]), 0, :, 0]
    assert path[:, 0].max() > 200  # it got past
    assert np.abs(path[:, 1] - 250).max() >= 2 * c.body_radius - 1


def test_without_bodies_or_leaders_lead_the_v1_artifacts_return():
    """The behaviours above are what the new rules buy: v1 fails the chase test."""
    v1 = load_humans("v1")
    c = v1.game(GameConfig.for_task(2, 1))
    s = reset_batch(jax.random.key(0), c, 32)
    chased = np.asarray(play(jax.random.key(1), s, c, v1.humans, ToOnePlayer()).final.t)
    free = np.asarray(play(jax.random.key(1), s, c, v1.humans, StayRobot()).final.t)
    assert chased.mean() > 1.5 * free.mean()


def test_table_one_accuracy_moves_less_than_its_confidence_interval():
    from lfg.experiments.evaluate import evaluate_graph
    from lfg.experiments.reproduce import _test_sets
    from lfg.model.checkpoint import load_model
    from lfg.models import shipped_model_path

    model = load_model(shipped_model_path("3p"))
    acc, n = {}, {}
    for name in ("v1", "default"):
        parts = [
            evaluate_graph(ds, {"model": model.scores}, stride=20)
            for ds in _test_sets(4, 40, 0, load_humans(name))
        ]
        acc[name] = float(np.mean([p["accuracy"] for p in parts]))
        n[name] = sum(p["n_examples"] for p in parts)
    p = acc["v1"]
    half_width = 1.96 * np.sqrt(p * (1 - p) / n["v1"])
    assert abs(acc["default"] - acc["v1"]) <= half_width, acc
