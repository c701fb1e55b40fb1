"""The leader-follower-graph planner of Eq. 2 (paper Sec. IV-B) as a robot policy.

Each planning step the robot tries every action a: it predicts the next k raw steps
(humans keep their current velocity, the robot repeats a), feeds them to the streaming
leadership model from its current state, and takes the action whose predicted scores
w^{t+k}(a) maximise the objective. All actions of all games run as one batch, and only
what the objective reads is computed: the score rows it names (`objectives` `reads`), at
the model observations the k steps reach, the pairs not involving the robot once for all
actions (`lfg.model.streaming.rows_after_variants`; the same values as advancing every
pair every step, `score_rows=False`).

The planner's memory holds the real game's `lfg.graph.OnlineGraph`, advanced one raw
step per game step: its scores, greedy G* and ultimate goals give the target, and its
streaming state is where the action variants start.
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.actions import ACTION_DELTA
from lfg.game.config import GameConfig
from lfg.game.core import N_ACTIONS
from lfg.game.state import GameState
from lfg.graph import OnlineGraph
from lfg.planning.motion import batch_first_positions, closest_human, move_toward, pick_rows
from lfg.planning.objectives import FollowRobot, LeadToGoal
from lfg.planning.task import TaskSpec

TARGETS = ("closest", "influential", "task")
NO_FOLLOWER_RULES = ("lowest_index", "closest")


def _code(value: Any, names: tuple[str, ...], field: str) -> jax.Array:
    """A rule given by name (or already as its index array) as an int32 index array."""
    if isinstance(value, str):
        if value not in names:
            raise LfgError(field, f"unknown rule {value!r}; allowed {list(names)}")
        return jnp.asarray(names.index(value), jnp.int32)
    return jnp.asarray(value, jnp.int32)


# Unit displacement of each action, as (dx, dy) rows.
_DELTA = jnp.asarray(ACTION_DELTA)  # (5, 2) unit moves of the action codes


class PlannerState(eqx.Module):
    """graph: the `OnlineGraph` of the real games (batch first: scores, G*, goals, and the
    model's streaming state); vel: (G, A, 2) smoothed velocities; action: (G,) the
    committed action; target: (G,) the targeted human; task: the task."""

    graph: OnlineGraph
    vel: jax.Array
    action: jax.Array
    target: jax.Array
    task: TaskSpec

    @property
    def stream(self) -> Any:
        """The model's streaming state over the real game (`graph.stream`)."""
        return self.graph.stream

    @property
    def w(self) -> jax.Array:
        """(G, A, A + M) current scores (`graph.w`)."""
        return self.graph.w


def predict_positions(
    pos: jax.Array, vel: jax.Array, config: GameConfig, horizon: int
) -> jax.Array:
    """Constant-velocity futures for every robot action (paper Sec. IV-B).

    pos, vel: (G, A, 2) positions and human velocities now. Humans keep `vel`; the robot
    repeats action a at its speed. Returns (k, N_ACTIONS, G, A, 2) positions at steps
    t + 1 .. t + k, clipped to the canvas.
    """
    r = config.robot_index
    h = jnp.arange(1, horizon + 1, dtype=jnp.float32)[:, None, None, None, None]
    p = jnp.broadcast_to(pos + h * vel, (horizon, N_ACTIONS) + pos.shape)
    robot = pos[None, None, :, r] + h[..., 0] * (config.robot_speed * _DELTA[None, :, None, :])
    p = p.at[:, :, :, r].set(robot)
    return jnp.clip(p, 0.0, config.canvas)


class LFGPolicy(eqx.Module):
    """Plan with the leader-follower graph (Eq. 2).

    Attributes:
        params: the leadership model's `ModelParams` (traced arrays).
        objective: the r of Eq. 2, e.g. `FollowRobot()` (Eq. 3/4) or `LeadToGoal()` (Eq. 5).
        target: "closest" (the human nearest the robot: LFG_closest_pursuer), "influential"
            (i* of the current graph: LFG_influential_pursuer) or "task" (the task's human).
        horizon: k, raw steps predicted ahead (at least the model's down-sampling factor,
            so that the prediction reaches at least one new model observation).
        replan_every: raw steps between decisions; the action is held in between. Default
            1: a decision every step, as Eq. 2 says (0 = the model's down-sampling factor;
            holding an action for 10 steps moves the robot 50 units, too coarse to block
            or lead a human: docs/planning.md has the measurements).
        vel_decay: weight of the newest step in the humans' velocity estimate.
        flat: when no action changes the objective by more than this, the robot is too far
            to influence its target and heads for the point `lead` steps ahead of it
            instead (the "pursuer" of the paper's policy names). 0 disables.
        lead: steps ahead of the target human the robot aims for when pursuing.
        no_followers: whom "influential" targets when no human has a follower:
            "lowest_index" (the graph's tie-break: human 0, the paper's rule read
            literally) or "closest" (the human nearest the robot).
        score_rows: advance the model only for the score rows the objective reads (its
            `reads`: the target's, and the robot's for Eq. 5), the same values several
            times cheaper; False, or an objective without `reads`: every row, every step.
    """

    params: Any
    objective: Any = eqx.field(static=True)
    # The target rule, `flat` and `no_followers` are traced arrays (given as names and
    # numbers), so that the paper's LFG policies and their ablations share one compiled
    # planner per game setting.
    target: jax.Array = eqx.field(
        converter=lambda v: _code(v, TARGETS, "target"), default="influential"
    )
    horizon: int = eqx.field(static=True, default=20)
    replan_every: int = eqx.field(static=True, default=1)
    vel_decay: float = eqx.field(static=True, default=0.2)
    flat: jax.Array = eqx.field(converter=lambda v: jnp.asarray(v, jnp.float32), default=0.01)
    lead: float = eqx.field(static=True, default=20.0)
    no_followers: jax.Array = eqx.field(
        converter=lambda v: _code(v, NO_FOLLOWER_RULES, "no_followers"), default="lowest_index"
    )
    score_rows: bool = eqx.field(static=True, default=True)

    @property
    def target_name(self) -> str:
        return TARGETS[int(self.target)]

    @property
    def no_followers_name(self) -> str:
        return NO_FOLLOWER_RULES[int(self.no_followers)]

    def __check_init__(self) -> None:
        if not isinstance(self.horizon, int) or self.horizon < 1:
            raise LfgError(
                "k", f"the planning horizon k must be an integer >= 1, got {self.horizon!r}"
            )

    @property
    def every(self) -> int:
        return self.replan_every or int(self.params.config.downsample)

    @property
    def lane_period(self) -> int:
        """`lfg.game.lanes`: no random draws; the model's clock and the decision clock are
        the batch's shared counters."""
        return math.lcm(int(self.params.config.downsample), self.every)

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> PlannerState:
        if not config.has_robot:
            raise LfgError("config", "the LFG planner needs a robot in the game (has_robot)")
        if state.t.ndim != 1:
            raise LfgError("state", "the LFG planner takes a batch-last state with one batch axis")
        uses_task = not isinstance(self.target, jax.core.Tracer) and int(self.target) == 2
        if uses_task and not isinstance(task.target_human, jax.core.Tracer):
            th = jnp.asarray(task.target_human)
            if bool(((th < 0) | (th >= config.n_humans)).any()):
                raise LfgError(
                    "target_human",
                    f"the task's human must exist: allowed 0..{config.n_humans - 1}, got "
                    f"{sorted(set(th.ravel().tolist()))}",
                )
        g = state.t.shape[0]
        goal_pos = jnp.moveaxis(state.goal_pos, -1, 0)
        return PlannerState(
            graph=OnlineGraph.from_params(self.params, goal_pos, config.n_agents),
            vel=jnp.zeros((g, config.n_agents, 2)),
            action=jnp.zeros((g,), jnp.int32),
            target=jnp.zeros((g,), jnp.int32),
            task=task,
        )

    def choose_target(
        self, graph: OnlineGraph, pos: jax.Array, config: GameConfig, task: TaskSpec
    ) -> jax.Array:
        """(G,) int32 the human to influence, from the current graph; pos (G, A, 2)."""
        return choose_target(graph, pos, config, task, self.target, self.no_followers)

    def choose_target_closest(self, pos: jax.Array, config: GameConfig) -> jax.Array:
        """(G,) int32 the human nearest the robot; pos (G, A, 2)."""
        return closest_human(pos, config)

    def predict_scores(
        self, rs: PlannerState, pos: jax.Array, alive: jax.Array, config: GameConfig
    ) -> jax.Array:
        """(N_ACTIONS, G, A, A + M) scores after k predicted steps for each robot action,
        from the graph's streaming state; pos (G, A, 2), alive (G, M) now."""
        from lfg.model import streaming

        g, a = pos.shape[:2]
        tile = lambda x: jnp.broadcast_to(x, (N_ACTIONS,) + x.shape).reshape(
            (N_ACTIONS * x.shape[0],) + x.shape[1:]
        )
        stream = jax.tree.map(lambda x: tile(x) if x.ndim > 0 else x, rs.graph.stream)
        future = predict_positions(pos, rs.vel, config, self.horizon)  # (k, N_ACTIONS, G, A, 2)
        present = jnp.ones((N_ACTIONS * g, a), bool)
        alive_t = tile(alive)

        def one(stream, p):
            # Only the robot's pairs depend on the action: the rest are advanced once.
            return streaming.step_variants(
                self.params,
                stream,
                p.reshape(N_ACTIONS * g, a, 2),
                present,
                alive_t,
                config.robot_index,
                N_ACTIONS,
            )

        stream, ws = jax.lax.scan(one, stream, future)
        return ws[-1].reshape((N_ACTIONS, g) + ws.shape[2:])

    def action_values(
        self,
        rs: PlannerState,
        pos: jax.Array,
        alive: jax.Array,
        target: jax.Array,
        config: GameConfig,
    ) -> jax.Array:
        """(N_ACTIONS, G) the objective r of Eq. 2 for each robot action after k predicted
        steps; rs holds the graph updated with pos (G, A, 2), alive (G, M); target (G,)."""
        reads = getattr(self.objective, "reads", None)
        if self.score_rows and reads is not None:
            w_pred = self.predict_rows(rs, pos, alive, *reads(target, config), config)
        else:
            w_pred = self.predict_scores(rs, pos, alive, config)  # (N_ACTIONS, G, A, A + M)
        return self.objective(w_pred, jnp.broadcast_to(target, w_pred.shape[:2]), rs.task, config)

    def predict_rows(
        self,
        rs: PlannerState,
        pos: jax.Array,
        alive: jax.Array,
        rows: jax.Array,
        robot_row: bool,
        config: GameConfig,
    ) -> jax.Array:
        """`predict_scores` of the follower rows `rows` (G, R) (humans) and, if
        `robot_row`, the robot's only (other rows are not scored); the same numbers.

        Only the model observations the k predicted raw steps reach are computed (the
        streaming model skips the steps between them), and of those only the pairs the
        rows need: the humans' pairs that do not involve the robot once for all actions.
        """
        from lfg.model import streaming

        if config.robot_index != config.n_agents - 1:
            raise LfgError("config", "the planner needs the robot to be the last agent")
        ds, k = int(self.params.config.downsample), self.horizon
        future = predict_positions(pos, rs.vel, config, k)  # (k, N_ACTIONS, G, A, 2)
        # Predicted step i (raw step t + 1 + i) is observed when the stream's counter
        # t_s + i is a multiple of ds (`streaming.step`): at first, first + ds, ... < k.
        first = (-rs.graph.stream.t) % ds
        n_obs = -(-k // ds)
        idx = first + ds * jnp.arange(n_obs)
        seen = future[jnp.minimum(idx, k - 1)]  # (n_obs, N_ACTIONS, G, A, 2)
        valid = tuple(True if ds - 1 + i * ds < k else idx[i] < k for i in range(n_obs))
        present = jnp.ones(pos.shape[:2], bool)
        return streaming.rows_after_variants(
            self.params, rs.graph.stream, seen, valid, present, alive, rows, robot_row
        )

    def act(self, key, rs: PlannerState, state: GameState, config: GameConfig):
        # The one conversion from the game's batch-last layout to batch first.
        pos = batch_first_positions(state)  # (G, A, 2)
        vel_now = jnp.moveaxis(state.agent_vel, -1, 0)
        alive = jnp.moveaxis(state.goal_alive, -1, 0)  # (G, M)
        vel = (1 - self.vel_decay) * rs.vel + self.vel_decay * vel_now
        graph = rs.graph.update(pos, goal_alive=alive)
        rs = PlannerState(graph, vel, rs.action, rs.target, rs.task)
        t = state.live_step()

        def plan(rs: PlannerState):
            target = self.choose_target(rs.graph, pos, config, rs.task)
            value = self.action_values(rs, pos, alive, target, config)  # (N_ACTIONS, G)
            action = jnp.argmax(value, axis=0).astype(jnp.int32)
            # flat = 0 never chases: the spread is never below 0.
            ahead = pick_rows(pos, target) + self.lead * pick_rows(rs.vel, target)
            chase = move_toward(pos[:, config.robot_index].T, ahead.T, config.robot_speed)
            spread = value.max(axis=0) - value.min(axis=0)
            action = jnp.where(spread < self.flat, chase, action)
            return PlannerState(rs.graph, rs.vel, action, target, rs.task)

        rs = jax.lax.cond(t % self.every == 0, plan, lambda s: s, rs)
        return rs.action, rs


def choose_target(
    graph: OnlineGraph,
    pos: jax.Array,
    config: GameConfig,
    task: TaskSpec,
    target: jax.Array,
    no_followers: jax.Array,
) -> jax.Array:
    """(G,) int32 the human an LFG planner influences; pos (G, A, 2).

    target: 0 the closest human, 1 the most influential leader of G* (the closest when
    none is eligible), 2 the task's given human. no_followers: 1 makes an influential
    leader need a follower. Cooperative tasks ignore humans already bound for g* (paper
    Fig. 6d).
    """
    r = config.robot_index
    closest = closest_human(pos, config)
    exclude = jnp.zeros(graph.leader.shape, bool).at[..., r].set(True)
    goal = task.optimal_goal[:, None] if task.kind == "cooperative" else jnp.asarray(-1)
    best = graph.most_influential(
        exclude_goal=goal,
        exclude_mask=exclude,
        min_followers=(no_followers == 1).astype(jnp.int32),
    )
    influential = jnp.where(best >= 0, best, closest)
    given = jnp.broadcast_to(jnp.maximum(task.target_human, 0), closest.shape)
    pick = jnp.where(target == 0, closest, jnp.where(target == 1, influential, given))
    return pick.astype(jnp.int32)


def lfg_pursuer(model: Any, target: str, task_kind: str, **kw: Any) -> LFGPolicy:
    """The paper's LFG_closest_pursuer / LFG_influential_pursuer / edge-task policy.

    Adversarial and edge tasks maximise w_{i, r} (Eq. 3/4); the cooperative task maximises
    w_{i, r} + w_{r, g*} (Eq. 5).
    """
    params = getattr(model, "params", model)
    objective = LeadToGoal() if task_kind == "cooperative" else FollowRobot()
    return LFGPolicy(params=params, objective=objective, target=target, **kw)
