"""Stepping a live game: one jitted step of a mixed team, read back as a typed tick row."""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from lfg.game import team_step, traced
from lfg.game.actions import STAY
from lfg.web.rows import TickRow

if TYPE_CHECKING:
    from lfg.web.live_game import LiveGame

# A slot whose person has sent no keys yet: stays, no keys held, no sequence number.
NO_KEYS = (STAY, 0, -1)


@partial(jax.jit, static_argnums=(6, 7))
def _advance_jit(key, state, hstate, rstate, people, arrays, static, n_people):
    humans, robot, config = eqx.combine(arrays, static)
    ts = team_step(key, state, hstate, rstate, humans, robot, config, people=people)
    new, acts, lead = ts.state, ts.action, ts.leader[n_people : config.n_humans]
    # Everything the server reads back, in one float32 vector: one device->host copy per
    # tick instead of six (small ints and positions are exact in float32).
    f32 = jnp.float32
    out = jnp.concatenate(
        [
            new.agent_pos[..., 0].reshape(-1),
            new.goal_alive[..., 0].astype(f32),
            acts[..., 0].astype(f32),
            lead[..., 0].astype(f32),
            jnp.stack([new.done[0].astype(f32), new.first_captured[0].astype(f32)]),
        ]
    )
    return ts.key, new, ts.hstate, ts.rstate, out


def advance(key, state, hstate, rstate, people, humans, robot, config, n_people):
    """One step of a mixed team: people's actions, then simulated humans', then the robot's.

    Returns (key, state, hstate, rstate, packed): `packed` is the float32 vector
    `step_game` reads back. Models may be plain settings objects or Equinox modules
    holding arrays (a policy with model weights): their arrays are traced, the rest is
    static, as `eqx.filter_jit` does but without its per-call cost (~100 us, measured).
    The game's numbers are traced (`traced(config)`): games of one structure, whatever
    their canvas, speeds or body radius, share one compiled step.
    """
    arrays, static = eqx.partition((humans, robot, traced(config)), eqx.is_array)
    return _advance_jit(key, state, hstate, rstate, people, arrays, static, n_people)


class Stepped(NamedTuple):
    """One step of a live game: its tick row, whether the game is over, and if by capture."""

    row: TickRow
    done: bool
    captured: bool


def step_game(g: LiveGame, wall: float) -> Stepped:
    """Step `g` once with its people's latest keys (updates `g` in place), at Unix `wall`."""
    p = g.team.people
    held = [g.keys.get(s, NO_KEYS) for s in range(p)]
    people = np.array([[k[0]] for k in held], np.int32)
    g.key, g.state, g.hstate, g.rstate, packed = advance(
        g.key, g.state, g.hstate, g.rstate, people, g.humans, g.robot, g.config, p
    )
    v = np.asarray(packed)
    a, m = g.config.n_agents, g.config.n_goals
    pos, v = v[: 2 * a].reshape(a, 2), v[2 * a :]
    alive, acts, v = v[:m] > 0.5, v[m : m + a].astype(np.int64), v[m + a :]
    lead, (done, first) = v[:-2].astype(np.int32), v[-2:]
    leader = g.leader.copy()
    if g.team.sim_humans:
        leader[p : g.team.n_humans] = lead
    keys: list[list[int] | None] = [list(k[1:]) for k in held]
    keys += [None] * (a - p)
    row = TickRow(
        game_id=g.id,
        t=g.t,
        wall=wall,
        actions=acts.tolist(),
        keys=keys,
        pos=pos.tolist(),
        alive=alive.tolist(),
        leader=leader.tolist(),
    )
    g.t += 1
    g.pos, g.alive = row.pos, row.alive
    return Stepped(row, bool(done > 0.5), int(first) >= 0)
