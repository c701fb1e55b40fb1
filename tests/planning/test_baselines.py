import jax
import jax.numpy as jnp
import numpy as np

from lfg.experiments.tasks import CellSpec, initial_conditions, run_cell
from lfg.game.config import GameConfig
from lfg.game.core import make_state
from lfg.planning.baselines import ToFarthestGoal, ToGoalFarthestPlayer, ToOnePlayer, ToTargetGoal
from lfg.planning.motion import move_toward
from lfg.planning.policy import RandomRobot
from lfg.planning.task import TaskSpec


def test_move_toward_takes_the_larger_axis_and_stays_when_close():
    pos = jnp.array([100.0, 100.0])
    assert int(move_toward(pos, jnp.array([100.0, 200.0]), 5.0)) == 1
    assert int(move_toward(pos, jnp.array([100.0, 0.0]), 5.0)) == 2
    assert int(move_toward(pos, jnp.array([0.0, 90.0]), 5.0)) == 3
    assert int(move_toward(pos, jnp.array([300.0, 120.0]), 5.0)) == 4
    assert int(move_toward(pos, jnp.array([101.0, 102.0]), 5.0)) == 0


def _single(config, humans_xy, robot_xy, goals):
    return make_state([*humans_xy, robot_xy], goals, config)


def test_to_target_goal_goes_to_g_star_and_stays():
    c = GameConfig.for_task(4, 3)
    s = _single(
        c, [[50, 50], [60, 400], [450, 60]], [250, 250], [[100, 400], [400, 400], [400, 100]]
    )
    task = TaskSpec("cooperative", jnp.asarray(1), jnp.asarray(-1))
    pol = ToTargetGoal()
    rs = pol.init(None, s, c, task)
    from lfg.game.core import step

    for _ in range(60):
        a, rs = pol.act(None, rs, s, c)
        s = step(s, jnp.concatenate([jnp.zeros(3, jnp.int32), a[None]]), c)
    np.testing.assert_allclose(np.asarray(s.agent_pos[3]), [400, 400], atol=2.5)
    a, _ = pol.act(None, rs, s, c)
    assert int(a) == 0


def test_to_goal_farthest_player_heads_for_the_human_farthest_from_g_star():
    c = GameConfig.for_task(3, 2)
    s = _single(c, [[100, 100], [480, 480]], [250, 250], [[120, 120], [400, 100]])
    task = TaskSpec("cooperative", jnp.asarray(0), jnp.asarray(-1))
    pol = ToGoalFarthestPlayer()
    a, _ = pol.act(None, pol.init(None, s, c, task), s, c)
    assert int(a) in (1, 4)  # up or right: towards the human at (480, 480)


def test_to_farthest_goal_picks_the_goal_farthest_from_the_humans():
    c = GameConfig.for_task(3, 2)
    s = _single(c, [[100, 100], [120, 90]], [250, 250], [[110, 130], [450, 450]])
    pol = ToFarthestGoal()
    rs = pol.init(None, s, c, TaskSpec("adversarial", jnp.asarray(-1), jnp.asarray(-1)))
    assert int(rs.index) == 1


def test_to_one_player_chases_its_human():
    c = GameConfig.for_task(3, 1)
    s = _single(c, [[100, 250], [400, 250]], [250, 250], [[250, 450]])
    pol = ToOnePlayer()
    rs = pol.init(
        jax.random.key(0), s, c, TaskSpec("adversarial", jnp.asarray(-1), jnp.asarray(-1))
    )
    a, _ = pol.act(None, rs, s, c)
    assert int(a) == (3 if int(rs.index) == 0 else 4)


def test_every_policy_of_a_cell_starts_from_the_same_games():
    cell = CellSpec("cooperative", 4, 3, 6, seed=11)
    s1, t1, _ = initial_conditions(cell)
    s2, t2, _ = initial_conditions(cell)
    np.testing.assert_array_equal(np.asarray(s1.agent_pos), np.asarray(s2.agent_pos))
    np.testing.assert_array_equal(np.asarray(t1.optimal_goal), np.asarray(t2.optimal_goal))
    out = run_cell(
        cell, {"random": RandomRobot(), "target": ToTargetGoal()}, keep_trajectories=True
    )
    a, b = out["random"].trajectory, out["target"].trajectory
    np.testing.assert_array_equal(np.asarray(a.agent_pos[0]), np.asarray(b.agent_pos[0]))
    for o in out.values():
        assert o.game_time.shape == (6,) and (o.game_time <= 1000).all()
        assert ((o.captured >= 0) | ~o.success).all()


def test_a_user_policy_in_a_few_lines_plays_in_an_experiment():
    from dataclasses import dataclass

    import jax.numpy as jnp

    from lfg.experiments.tasks import CellSpec, run_cell
    from lfg.planning.motion import move_toward

    @dataclass(frozen=True)
    class ToCentre:  # the docs/planning.md example
        def init(self, key, state, config, task):
            return ()

        def act(self, key, rstate, state, config):
            r = config.robot_index
            centre = jnp.full_like(state.agent_pos[r], config.canvas / 2)
            return move_toward(state.agent_pos[r], centre, config.robot_speed), rstate

    cell = CellSpec("adversarial", 3, 2, 2, seed=0, max_steps=200)
    out = run_cell(cell, {"centre": ToCentre()}, keep_trajectories=True)["centre"]
    robot = np.asarray(out.trajectory.agent_pos)[:, 2]  # (R, 2, G)
    for g, n in enumerate(np.asarray(out.trajectory.length)):
        gap = np.abs(robot[:n, :, g] - 250.0)  # (n, 2)
        l1 = gap.sum(axis=1)
        assert (np.diff(l1) <= 1e-4).all()  # always closing in on the centre
        if n > 100:  # 100 steps of 5 units cross any 500 x 500 canvas
            assert gap[-1].max() <= 2.5
