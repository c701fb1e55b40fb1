import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from lfg.game.config import GameConfig
from lfg.game.core import make_state, reset_batch
from lfg.game.rollout import play
from lfg.humans.assigned import AssignedLeaderHumans, AssignedState
from lfg.humans.targets import FixedTarget, NearestTarget, SocialTarget
from lfg.humans.task import TaskHumans
from lfg.planning.policy import RandomRobot, StayRobot


def test_assigned_leader_agents_close_in_on_their_leaders():
    c = GameConfig(n_humans=3, n_goals=2, max_steps=300)
    n = 32
    s = reset_batch(jax.random.key(0), c, n)
    # Agent 0 follows goal 0, agent 1 follows agent 0, agent 2 follows goal 1.
    lead = jnp.tile(jnp.array([[3], [0], [4]]), (1, n))
    tr = play(jax.random.key(1), s, c, AssignedLeaderHumans(), hstate=AssignedState(lead))
    ents = np.concatenate(
        [
            np.asarray(tr.agent_pos),
            np.broadcast_to(np.asarray(s.goal_pos), (tr.agent_pos.shape[0],) + s.goal_pos.shape),
        ],
        axis=1,
    )
    lead_np = np.asarray(lead)
    for i in range(3):
        d = np.linalg.norm(
            ents[:, i]
            - ents[np.arange(ents.shape[0])[:, None], lead_np[i], :, np.arange(n)].transpose(
                0, 2, 1
            ),
            axis=1,
        )
        start, mid = d[0], d[min(150, d.shape[0] - 1)]
        far = start > 60
        assert (mid[far] < start[far]).mean() > 0.9
    np.testing.assert_array_equal(np.asarray(tr.leader[0]), lead_np)


def test_same_key_same_games():
    c = GameConfig(n_humans=2, n_goals=2, max_steps=50)
    s = reset_batch(jax.random.key(0), c, 4)
    h = TaskHumans()
    a = play(jax.random.key(5), s, c, h)
    b = play(jax.random.key(5), s, c, h)
    np.testing.assert_array_equal(np.asarray(a.agent_pos), np.asarray(b.agent_pos))


def test_task_humans_reach_a_lone_goal_and_report_it_as_leader():
    c = GameConfig.for_task(4, 1)
    s = reset_batch(jax.random.key(2), c, 16)
    tr = play(jax.random.key(3), s, c, TaskHumans(), StayRobot())
    assert (np.asarray(tr.final.first_captured) == 0).mean() > 0.9
    lead = np.asarray(tr.leader)
    # A human's leader is the lone goal, or another human it follows; never itself.
    humans = lead[:, :3]
    assert np.isin(humans, [0, 1, 2, c.n_agents]).all() and (lead[:, 3] == -1).all()
    assert (humans == c.n_agents).mean() > 0.8
    assert all((humans[:, i] != i).all() for i in range(3))


def test_fixed_target_never_changes_and_nearest_starts_nearest():
    c = GameConfig.for_task(3, 3)
    s = reset_batch(jax.random.key(4), c, 8)
    tr = play(jax.random.key(5), s, c, TaskHumans(target_rule=FixedTarget()), RandomRobot())
    lead = np.asarray(tr.leader)[:, :2]
    assert (lead == lead[:1]).all()
    h = TaskHumans(target_rule=NearestTarget())
    hs = h.init(jax.random.key(0), s, c)
    d = np.linalg.norm(np.asarray(s.agent_pos)[:2, None] - np.asarray(s.goal_pos)[None], axis=2)
    np.testing.assert_array_equal(np.asarray(hs.target), d.argmin(axis=1))


def test_social_rule_lets_a_nearby_agent_heading_to_a_goal_pull_the_target():
    c = GameConfig.for_task(2, 2)  # one human and the robot
    rule = SocialTarget(weight=60.0, range=80.0, hysteresis=5.0, crowd=0.0)
    # The human is slightly nearer goal 0 (left); the robot beside it heads right to goal 1.
    s = make_state([[240.0, 250.0], [250.0, 260.0]], [[200.0, 250.0], [300.0, 250.0]], c)
    target = rule.initial(jax.random.key(0), s, c)
    assert int(target[0]) == 0
    still = jnp.zeros((2, 2))
    heading_right = jnp.array([[0.0, 0.0], [5.0, 0.0]])
    wait = jnp.zeros((1, 2), jnp.int32)  # (humans, goals)
    assert int(rule.update(None, target, still, wait, s, c)[0]) == 0
    assert int(rule.update(None, target, heading_right, wait, s, c)[0]) == 1
    # A human waiting long alone at its goal gives up on it ...
    waited = jnp.array([[200, 0]], jnp.int32)
    assert int(rule.update(None, target, still, waited, s, c)[0]) == 1
    # ... and, the wait being remembered per goal, does not turn back to it next step.
    assert int(rule.update(None, jnp.array([1]), still, waited, s, c)[0]) == 1


def test_waiting_humans_are_patient_while_another_walks_to_their_goal():
    from lfg.humans.task import TaskHumans

    c = GameConfig.for_task(4, 2)  # three humans and the robot; a capture needs two
    # Human 0 waits at goal 0; human 1 walks toward goal 0 from the right; human 2 and the
    # robot stand far away.
    s = make_state(
        [[100.0, 100.0], [300.0, 100.0], [400.0, 400.0], [450.0, 450.0]],
        [[100.0, 105.0], [400.0, 300.0]],
        c,
    )
    for patient, grows in ((True, False), (False, True)):
        hum = TaskHumans(patient_when_joined=patient)
        hs = hum.init(jax.random.key(0), s, c)
        assert hs.wait.shape == (3, 2) and int(hs.target[0]) == 0
        hs = dataclasses.replace(hs, heading=hs.heading.at[1].set(jnp.array([-1.0, 0.0])))
        s1 = type(s)(**{**s.__dict__, "agent_vel": s.agent_vel.at[1].set(jnp.array([-1.0, 0.0]))})
        _, hs1 = hum.act(jax.random.key(1), hs, s1, c)
        assert int(hs1.wait[0, 0]) == (1 if grows else 0)
        assert int(hs1.wait[0, 1]) == 0


def test_a_human_follows_an_agent_walking_just_ahead_in_its_direction():
    from lfg.humans.follow import FollowRule, init_follow, update_follow

    c = GameConfig.for_task(2, 1)  # one human and the robot
    s = make_state([[100.0, 100.0], [100.0, 120.0]], [[400.0, 400.0]], c)
    rule = FollowRule()
    fs = init_follow(c, ())
    up = jnp.array([[0.0, 1.0], [0.0, 5.0]])
    fs = update_follow(rule, fs, up, s, c)
    assert int(fs.leader[0]) == 1  # the robot, 20 units ahead, walking the same way
    # Walking head-on at the human does not make it a leader.
    fs2 = update_follow(rule, init_follow(c, ()), jnp.array([[0.0, 1.0], [0.0, -5.0]]), s, c)
    assert int(fs2.leader[0]) == -1
    # Once the leader is out of range, the human lets go and cools down.
    far = make_state([[100.0, 100.0], [100.0, 300.0]], [[400.0, 400.0]], c)
    fs3 = update_follow(rule, fs, up, far, c)
    assert int(fs3.leader[0]) == -1 and int(fs3.clock[0]) < 0
