"""A robot planner that predicts how the humans respond (the `LFG_plan_*` policies).

Differences from the paper's Eq. 2 planner (`lfg.planning.lfg_policy.LFGPolicy`):

1. Prediction: the humans walk towards their inferred leaders (`plan_predict`), so a human
   the graph has following the robot (or predicted to start following it) turns with it.
2. Search: every sequence of `segments` macro-actions over the horizon (`plan_search`),
   replanned every `replan_every` raw steps; the best sequence's next actions are held in
   the planner state in between (receding horizon). Default (tuned on seeds other than the
   evaluation's, docs/planning.md): one segment, the 5 actions held for k steps, replanned
   every step, as Eq. 2 decides: the response prediction and the objective are what differ.
3. Objective over the horizon: the objective is scored at every model observation the
   prediction reaches (k / downsample of them) and summed (`discount` per observation).
   The adversarial objective has both of Eq. 4's terms (`objectives.Distract`).

Scoring: the leadership model is advanced only at the down-sampled observations of the
predicted future (it never sees the raw steps in between), from the real game's streaming
state tiled over the sequences: one batched call over S sequences x G games.
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from lfg.errors import LfgError
from lfg.game.config import GameConfig
from lfg.game.state import GameState
from lfg.graph import OnlineGraph
from lfg.planning.lfg_policy import (
    NO_FOLLOWER_RULES,
    TARGETS,
    _code,
    batch_first_positions,
    choose_target,
    pick_rows,
)
from lfg.planning.motion import move_toward
from lfg.planning.objectives import Distract, FollowRobot, GuideToGoal
from lfg.planning.plan_lead import LEAD, LeadMacro, lead_point
from lfg.planning.plan_predict import ResponseModel, predict_responses
from lfg.planning.plan_search import best_sequence, macro_sequences
from lfg.planning.task import TaskSpec

# What the planner does when no sequence changes the objective by more than `flat`.
FALLBACKS = ("pursue", "lead")


def _lead_macro(v: Any) -> LeadMacro | None:
    """A `LeadMacro`, from itself, True (the defaults) or a dict of its fields (JSON)."""
    if v is None or v is False:
        return None
    if v is True:
        return LeadMacro()
    if isinstance(v, dict):
        try:
            return LeadMacro(**v)
        except TypeError as e:
            raise LfgError(
                "leading", f"unknown field: {e}; allowed {list(LeadMacro.__dataclass_fields__)}"
            ) from None
    if isinstance(v, LeadMacro):
        return v
    raise LfgError("leading", f"must be a LeadMacro, true, a dict of its fields or null, got {v!r}")


class PlanState(eqx.Module):
    """graph: the real games' `OnlineGraph`; vel: (G, A, 2) smoothed velocities; plan:
    (G, k) int32 the best sequence of the last planning step; since: () int32 steps since
    it; chase: (G,) bool the scores were flat (pursue the target instead); target: (G,)
    int32 the targeted human; task: the task."""

    graph: OnlineGraph
    vel: jax.Array
    plan: jax.Array
    since: jax.Array
    chase: jax.Array
    target: jax.Array
    task: TaskSpec


def team_goal(graph: OnlineGraph, target: jax.Array, n_humans: int) -> jax.Array:
    """(G,) int32 the collective goal g of Eq. 4: the ultimate goal (in G*) of the most
    humans; with none bound for a goal, the goal the target scores highest."""
    m = graph.w.shape[-1] - graph.leader.shape[-1]
    a = graph.leader.shape[-1]
    bound = graph.goal[:, :n_humans, None] == jnp.arange(m)  # (G, H, M)
    counts = bound.sum(1)
    rows = jnp.take_along_axis(graph.w, target[:, None, None], axis=1)[:, 0, a:]  # (G, M)
    return jnp.where(counts.max(1) > 0, jnp.argmax(counts, 1), jnp.argmax(rows, 1)).astype(
        jnp.int32
    )


def quorum_distance(
    humans: jax.Array, goal_pos: jax.Array, alive: jax.Array, needed: int
) -> jax.Array:
    """(...) how far the humans are from capturing a goal: over the live goals, the least
    distance within which `needed` humans stand of it (the `needed`-th nearest human).

    humans (..., G, H, 2); goal_pos (G, M, 2); alive (G, M) bool.
    """
    d = jnp.linalg.norm(humans[..., :, None, :] - goal_pos[:, None], axis=-1)  # (..., G, H, M)
    kth = jnp.sort(d, axis=-2)[..., needed - 1, :]  # (..., G, M)
    return jnp.where(alive, kth, 1e3).min(-1)  # no live goal: far (no inf in the sums)


def observe_rows(
    params: Any,
    lstm: Any,
    prev_pos: jax.Array,
    prev_present: jax.Array,
    goal_pos: jax.Array,
    pos: jax.Array,
    present: jax.Array,
    alive: jax.Array,
    rows: jax.Array,
) -> tuple[Any, jax.Array]:
    """One model observation for the followers `rows` (B, F) only.

    lstm: the `LSTMState` of those rows, (B, F, C, H) per field; prev_pos (B, A, 2),
    prev_present (B, A): the last observation; goal_pos (B, M, 2); pos (B, A, 2), present
    (B, A), alive (B, M): this observation. Returns (new row states, w (B, A, A + M)) with
    the rows' scores, exactly those of `streaming.observe` (every pair is its own LSTM and
    a row's softmax is over its own candidates), and zeros in every other row.
    """
    from lfg.model.network import candidate_mask, masked_softmax, step_logits
    from lfg.model.preprocess import build_pairs, full_to_candidate

    cfg = params.config
    b, a = pos.shape[:2]
    m = goal_pos.shape[1]
    p = jnp.where(present[..., None], pos, 0.0).astype(jnp.float32)
    prev = jnp.where(prev_present[..., None], prev_pos, p)
    pairs = build_pairs(cfg.features, cfg.downsample, p, prev, present, goal_pos, alive, rows)
    lstm, logits = step_logits(params, lstm, pairs)
    w_cand = masked_softmax(logits, candidate_mask(pairs))  # (B, F, C)
    inv = jnp.asarray(full_to_candidate(a, m))[rows]  # (B, F, A + M)
    w_rows = jnp.where(inv >= 0, jnp.take_along_axis(w_cand, jnp.maximum(inv, 0), -1), 0.0)
    w = jnp.zeros((b, a, a + m), jnp.float32).at[jnp.arange(b)[:, None], rows].set(w_rows)
    return lstm, w


class PlanPolicy(eqx.Module):
    """Plan over action sequences with a prediction of the humans' responses.

    Attributes:
        params: the leadership model's `ModelParams` (traced arrays).
        objective: scored at each predicted model observation and summed, e.g. `Distract()`.
        target: "closest", "influential" or "task", as `LFGPolicy` (traced).
        horizon: k raw steps predicted, a multiple of the model's down-sampling factor.
        segments: raw steps of each segment of a sequence (they add up to k); empty (the
            default): one segment of k steps.
        macros: the macro set of each segment, or one for all (`plan_search.MACRO_SETS`);
            the sequences are every combination (default: "dash", the 5 actions held for
            k steps).
        walk_period: a walk moves once every this many steps.
        clock_walks: walks move on the game steps that are multiples of `walk_period`
            (`sequences_at`); False: on the first planned step and every `walk_period`-th.
        replan_every: raw steps between planning steps (1..k).
        discount: weight of each later observation's objective (1: plain sum).
        vel_decay: weight of the newest step in the humans' velocity estimate.
        flat: when no sequence changes the summed objective by more than this, pursue the
            point `lead` steps ahead of the target instead (as `LFGPolicy`).
        lead: steps ahead of the target the pursuit aims for.
        no_followers: the rule for i* when no human has a follower (as `LFGPolicy`).
        response: the humans' response model of the prediction (`ResponseModel`).
        score_rows: advance the model only for the rows (followers) of the target and the
            robot, all the shipped objectives read (`observe_rows`, about A / 2 times
            cheaper); False: every row (an objective that reads other rows needs it).
        leading: add the closed-loop lead macro (`plan_lead.LeadMacro`) to every segment's
            macro set; None: open-loop macros only.
        quorum_weight: adds this times the predicted quorum distance (`quorum_distance`, in
            units of 100) at every predicted model observation to the objective (0: off).
            Adversarial: how far the humans are from capturing any goal.
        fallback: what the robot does when the objective is flat (spread < `flat`):
            "pursue" the point `lead` steps ahead of the target (as `LFGPolicy`), or "lead"
            the target with the lead macro (needs `leading`).
    """

    params: Any
    objective: Any = eqx.field(static=True)
    target: jax.Array = eqx.field(
        converter=lambda v: _code(v, TARGETS, "target"), default="influential"
    )
    horizon: int = eqx.field(static=True, default=20)
    # Tuples (lists from JSON settings are converted): static fields must be hashable.
    segments: tuple[int, ...] = eqx.field(static=True, converter=tuple, default=())
    macros: tuple[str, ...] = eqx.field(static=True, converter=tuple, default=("dash",))
    walk_period: int = eqx.field(static=True, default=5)
    clock_walks: bool = eqx.field(static=True, default=True)
    replan_every: int = eqx.field(static=True, default=1)
    discount: float = eqx.field(static=True, default=1.0)
    vel_decay: float = eqx.field(static=True, default=0.2)
    flat: jax.Array = eqx.field(converter=lambda v: jnp.asarray(v, jnp.float32), default=0.01)
    lead: float = eqx.field(static=True, default=20.0)
    no_followers: jax.Array = eqx.field(
        converter=lambda v: _code(v, NO_FOLLOWER_RULES, "no_followers"), default="lowest_index"
    )
    response: ResponseModel = eqx.field(static=True, default=ResponseModel())
    score_rows: bool = eqx.field(static=True, default=True)
    leading: LeadMacro | None = eqx.field(static=True, default=None, converter=_lead_macro)
    fallback: str = eqx.field(static=True, default="pursue")
    quorum_weight: float = eqx.field(static=True, default=0.0)

    def __check_init__(self) -> None:
        ds = int(self.params.config.downsample)
        k = self.horizon
        if self.fallback not in FALLBACKS:
            raise LfgError("fallback", f"must be one of {list(FALLBACKS)}, got {self.fallback!r}")
        if self.fallback == "lead" and self.leading is None:
            raise LfgError("fallback", "'lead' needs the lead macro (leading=true)")
        if not isinstance(k, int) or k < ds or k % ds:
            raise LfgError("k", f"the horizon must be a positive multiple of {ds}, got {k!r}")
        if sum(self.segment_lengths) != k:
            raise LfgError("segments", f"must add up to the horizon {k}, got {self.segments!r}")
        if len(self.macros) not in (1, len(self.segment_lengths)):
            raise LfgError(
                "macros",
                f"need one macro set, or one per segment ({len(self.segment_lengths)}), "
                f"got {self.macros!r}",
            )
        if not isinstance(self.replan_every, int) or not 1 <= self.replan_every <= k:
            raise LfgError("replan_every", f"must be in 1..{k}, got {self.replan_every!r}")

    @property
    def lane_period(self) -> int:
        """`lfg.game.lanes`: no random draws; the model's clock, the planning clock, the
        walks' and the lead macro's clocks are the batch's shared step."""
        periods = [int(self.params.config.downsample), self.replan_every, self.walk_period]
        if self.leading is not None:
            periods.append(self.leading.period)
        return math.lcm(*periods)

    @property
    def has_lead(self) -> bool:
        """Whether the sequences include the lead macro."""
        return self.leading is not None

    @property
    def segment_lengths(self) -> tuple[int, ...]:
        """The segments' raw steps (one segment of k steps when `segments` is empty)."""
        return self.segments or (self.horizon,)

    @property
    def segment_macros(self) -> tuple[str, ...]:
        """The macro set of each segment (one set given: the same for every segment)."""
        n = len(self.segment_lengths)
        return self.macros * n if len(self.macros) == 1 else self.macros

    @property
    def sequences(self) -> jax.Array:
        """(S, k) int32 the candidate action sequences (walks in phase 0)."""
        return macro_sequences(
            self.segment_lengths, self.segment_macros, self.walk_period, lead=self.has_lead
        )

    def sequences_at(self, t: jax.Array) -> jax.Array:
        """(S, k) int32 the sequences planned at game step t: with `clock_walks`, a walk
        moves on the game steps that are multiples of `walk_period`, so that a walk chosen
        again at every planning step still moves once every `walk_period` steps (a walk
        always in phase 0 would move at every planning step, as a dash)."""
        if not self.clock_walks or not any(m in ("walk", "both") for m in self.macros):
            return self.sequences
        p = self.walk_period
        # Planned step i is game step t + i (the action taken now is step 0).
        phases = jnp.stack(
            [
                macro_sequences(self.segment_lengths, self.segment_macros, p, ph, self.has_lead)
                for ph in range(p)
            ]
        )
        return phases[t % p]

    def init(self, key, state: GameState, config: GameConfig, task: TaskSpec) -> PlanState:
        if not config.has_robot:
            raise LfgError("config", "the planner needs a robot in the game (has_robot)")
        if state.t.ndim != 1:
            raise LfgError("state", "the planner takes a batch-last state with one batch axis")
        g = state.t.shape[0]
        goal_pos = jnp.moveaxis(state.goal_pos, -1, 0)
        return PlanState(
            graph=OnlineGraph.from_params(self.params, goal_pos, config.n_agents),
            vel=jnp.zeros((g, config.n_agents, 2)),
            plan=jnp.zeros((g, self.horizon), jnp.int32),
            since=jnp.zeros((), jnp.int32),
            chase=jnp.zeros((g,), bool),
            target=jnp.zeros((g,), jnp.int32),
            task=task,
        )

    def choose_target(
        self, graph: OnlineGraph, pos: jax.Array, config: GameConfig, task: TaskSpec
    ) -> jax.Array:
        """(G,) int32 the human to influence (the rule of `LFGPolicy.choose_target`)."""
        return choose_target(graph, pos, config, task, self.target, self.no_followers)

    def sequence_values(
        self,
        rs: PlanState,
        sequences: jax.Array,
        target: jax.Array,
        pos: jax.Array,
        alive: jax.Array,
        goal_pos: jax.Array,
        config: GameConfig,
        t: jax.Array | int = 0,
    ) -> jax.Array:
        """(S, G) the objective summed over the predicted model observations.

        sequences (S, k); target (G,); pos (G, A, 2); alive (G, M); goal_pos (G, M, 2);
        t: the game step (the lead macro's walk clock).
        """
        from lfg.model import streaming

        s, g, a = sequences.shape[0], pos.shape[0], pos.shape[1]
        ds = int(self.params.config.downsample)
        graph = rs.graph
        future = predict_responses(
            pos,
            rs.vel,
            graph.leader,
            graph.goal,
            goal_pos,
            alive,
            sequences,
            config,
            self.response,
            self.leading,
            target,
            t,
            lead_point(rs.task, goal_pos),
        )  # fmt: skip  (k, S, G, A, 2)
        # Predicted step i (0-based, raw step t + 1 + i) is observed when the stream's
        # counter t_s + i is a multiple of ds (`streaming.step`).
        first = (-graph.stream.t) % ds
        idx = first + ds * jnp.arange(self.horizon // ds)
        seen = future[idx].reshape((len(idx), s * g, a, 2))

        def tile(x: jax.Array) -> jax.Array:
            return jnp.broadcast_to(x, (s,) + x.shape).reshape((s * x.shape[0],) + x.shape[1:])

        present = jnp.ones((s * g, a), bool)
        alive_t = tile(alive)
        tgt = jnp.broadcast_to(target, (s, g))
        goal = team_goal(graph, target, config.n_humans)
        extra = {"goal": goal} if getattr(self.objective, "needs_team_goal", False) else {}

        if self.score_rows:
            # Only the rows of the target and the robot: the objective reads no other.
            rows = jnp.stack([target, jnp.full_like(target, config.robot_index)], 1)
            rows_t = tile(rows)
            st = graph.stream
            gi = jnp.arange(g)[:, None]
            lstm = jax.tree.map(lambda x: tile(x[gi, rows]), st.lstm)
            carry0 = (lstm, tile(st.prev_pos), tile(st.prev_present))
            goal_pos_t = tile(st.goal_pos)

            def one(carry, p):
                lstm, prev_pos, prev_present = carry
                lstm, w = observe_rows(
                    self.params, lstm, prev_pos, prev_present, goal_pos_t, p, present, alive_t,
                    rows_t,
                )  # fmt: skip
                w = w.reshape((s, g) + w.shape[1:])
                return (lstm, p, present), self.objective(w, tgt, rs.task, config, **extra)

            _, values = jax.lax.scan(one, carry0, seen)  # (n_obs, S, G)
        else:
            stream = jax.tree.map(lambda x: tile(x) if x.ndim > 0 else x, graph.stream)

            def one(stream, p):
                stream, w = streaming.observe(self.params, stream, p, present, alive_t)
                w = w.reshape((s, g) + w.shape[1:])
                return stream, self.objective(w, tgt, rs.task, config, **extra)

            _, values = jax.lax.scan(one, stream, seen)  # (n_obs, S, G)
        if self.quorum_weight:
            needed = min(config.needed, config.n_humans)
            q = quorum_distance(future[idx][..., : config.n_humans, :], goal_pos, alive, needed)
            values = values + self.quorum_weight * q / 100.0
        weights = self.discount ** jnp.arange(values.shape[0], dtype=jnp.float32)
        return jnp.tensordot(weights, values, axes=1)

    def act(self, key, rs: PlanState, state: GameState, config: GameConfig):
        pos = batch_first_positions(state)  # (G, A, 2)
        vel_now = jnp.moveaxis(state.agent_vel, -1, 0)
        alive = jnp.moveaxis(state.goal_alive, -1, 0)  # (G, M)
        goal_pos = jnp.moveaxis(state.goal_pos, -1, 0)
        vel = (1 - self.vel_decay) * rs.vel + self.vel_decay * vel_now
        graph = rs.graph.update(pos, goal_alive=alive)
        rs = eqx.tree_at(lambda s: (s.graph, s.vel), rs, (graph, vel))
        t = state.live_step()

        def plan(rs: PlanState) -> PlanState:
            target = self.choose_target(rs.graph, pos, config, rs.task)
            values_fn = lambda seqs: self.sequence_values(  # noqa: E731
                rs, seqs, target, pos, alive, goal_pos, config, t
            )
            _, best, spread = best_sequence(values_fn, self.sequences_at(t))
            return PlanState(
                rs.graph, rs.vel, best, jnp.zeros((), jnp.int32), spread < self.flat, target,
                rs.task,
            )  # fmt: skip

        rs = jax.lax.cond(t % self.replan_every == 0, plan, lambda s: s, rs)
        planned = rs.plan[:, jnp.minimum(rs.since, self.horizon - 1)]
        if self.leading is not None:
            led = self.leading.action(
                pos[:, config.robot_index],
                pick_rows(pos, rs.target),
                pick_rows(rs.vel, rs.target),
                goal_pos,
                alive,
                t,
                lead_point(rs.task, goal_pos),
            )
            planned = jnp.where(planned == LEAD, led, planned)
        if self.fallback == "lead":
            chase = led
        else:
            # Pursuit is recomputed every step (the target moves), not held.
            ahead = pick_rows(pos, rs.target) + self.lead * pick_rows(rs.vel, rs.target)
            chase = move_toward(pos[:, config.robot_index].T, ahead.T, config.robot_speed)
        action = jnp.where(rs.chase, chase, planned).astype(jnp.int32)
        return action, eqx.tree_at(lambda s: s.since, rs, rs.since + 1)


# The edge planner's defaults (chosen on the tuning seeds, docs/planning.md): two segments,
# 10 + 30 steps, each stay, a dash or the lead macro (36 sequences).
EDGE_PLAN: dict[str, Any] = {
    "horizon": 40,
    "segments": (10, 30),
    "macros": ("dash", "dash"),
    "leading": LeadMacro(),
}


# The adversarial planner's defaults (chosen on the tuning seeds, docs/planning.md): the
# lead macro among the sequences and as the fallback when the objective is flat, and the
# predicted quorum distance beside Eq. 4.
ADVERSARIAL_PLAN: dict[str, Any] = {
    "leading": LeadMacro(),
    "fallback": "lead",
    "quorum_weight": 5.0,
}


def plan_pursuer(model: Any, target: str, task_kind: str, **kw: Any) -> PlanPolicy:
    """`LFG_plan_closest` / `LFG_plan_influential` / `LFG_plan_edge`.

    Adversarial: Eq. 4 with both terms (`Distract`) plus the quorum distance, from
    `ADVERSARIAL_PLAN` (each of its settings can be given); cooperative: Eq. 5 plus
    w_{i*, g*} (`GuideToGoal`); edge: w_{i, r} (`FollowRobot`), each summed over the
    horizon. The edge task starts from `EDGE_PLAN`; a given horizon, segments or macros
    replace its three shape settings together.
    """
    if task_kind == "adversarial":
        if "leading" in kw and kw["leading"] in (None, False) and "fallback" not in kw:
            kw["fallback"] = "pursue"  # the lead macro turned off: its fallback with it
        kw = {**ADVERSARIAL_PLAN, **kw}
    if task_kind == "edge":
        shape = ("horizon", "segments", "macros")
        base = {"leading": EDGE_PLAN["leading"]}
        if not any(k in kw for k in shape):
            base.update({k: EDGE_PLAN[k] for k in shape})
        kw = {**base, **kw}
    params = getattr(model, "params", model)
    default = {"adversarial": Distract(), "cooperative": GuideToGoal()}.get(
        task_kind, FollowRobot()
    )
    objective = kw.pop("objective", default)
    return PlanPolicy(params=params, objective=objective, target=target, **kw)
