"""The authoritative game server: one clock for every live game of this process.

Each tick (1 / tick_rate s) the engine steps every playing game with `lfg.game.step`
(people's actions from their latest key state; simulated humans and the robot from their
models), writes every game's tick in ONE database transaction, and only then sends the new
positions to the browsers. So a tick a client has seen is a tick that is stored: a crash
loses at most the ticks in flight.

A game pauses while one of its people is disconnected; they may return within the grace
period (a reload resumes the same game), after a short countdown. Past the grace period
the game ends as incomplete. A failed database write pauses stepping (nothing unsaved is
shown) and is retried every tick.

The `Engine` wires the parts, one module each:
    game_factory  building a new game of a team (start state, models, robot task)
    stepping      one jitted step of a live game, read back as a `TickRow`
    clock         the tick schedule and its statistics (`TickStats`)
    matchmaking   the lobby: waiting people -> teams -> seats
    rows          the typed records written to the database (`TickRow`, `Ending`)
    live_game     one live game and what its people are told; conn: one WebSocket
    live          the researcher's live view (the leader-follower graph)
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import random
import secrets
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from lfg.web import db as dbm
from lfg.web.clock import TickStats, run_clock
from lfg.web.conn import SEND_QUEUE, Conn
from lfg.web.game_factory import GameFactory, check_team, make_task
from lfg.web.live import live_summary, warm_live_graph, watch
from lfg.web.live_game import LiveGame, end_message
from lfg.web.lobby import Lobby, Waiter
from lfg.web.matchmaking import Matchmaker, assign_leaders, draw_slots, seat, seat_team, unseat
from lfg.web.messages import CLOSE_POLICY, Hello, Keys, Ping, error
from lfg.web.rows import Ending, TickRow
from lfg.web.security import hash_token
from lfg.web.settings import TEAM_TASKS, Settings, TeamConfig
from lfg.web.stepping import Stepped, step_game

__all__ = [
    "SEND_QUEUE",
    "TEAM_TASKS",
    "Conn",
    "Engine",
    "LiveGame",
    "TickStats",
    "check_team",
    "make_task",
]

log = logging.getLogger("lfg.web")
SHUTDOWN = "The server was shut down."


@dataclass
class TickBatch:
    """What one tick writes (in one transaction) and, once written, sends."""

    rows: list[TickRow] = field(default_factory=list)
    endings: list[Ending] = field(default_factory=list)
    starts: list[int] = field(default_factory=list)
    sends: list[tuple[LiveGame, dict[str, Any]]] = field(default_factory=list)


class Engine:
    """The live games of one server process: wires the database worker, the clock,
    matchmaking, the game factory and the participants' protocol."""

    def __init__(self, settings: Settings, db: dbm.Database) -> None:
        self.s = settings
        self.db_sync = db
        self.server_id = settings.server_id or secrets.token_hex(8)
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="lfg-db")
        self.factory = GameFactory()
        self._live_warm: dict[tuple, asyncio.Future] = {}
        self.matchmaker = Matchmaker(settings, self._start_game, self._record_lobby_timeout)
        self.games: dict[int, LiveGame] = {}
        self.teams: dict[str, TeamConfig] = {}
        self.stats = TickStats()
        self.rng = random.Random(secrets.randbits(64))
        self._pending: TickBatch | None = None
        self._tasks: list[asyncio.Task] = []
        self.storage_ok = True

    @property
    def lobby(self) -> Lobby:
        return self.matchmaker.lobby

    # ---- lifecycle ---------------------------------------------------------------------

    async def db(self, fn, *args, **kw):
        """Run a `Database` call on the one database thread (keeps SQLite single-writer)."""
        loop = asyncio.get_running_loop()
        return await loop.run_in_executor(self._pool, partial(fn, *args, **kw))

    async def start(self) -> None:
        d = self.db_sync
        await self.db(d.register_server, self.server_id, self.s.host)
        stale = None if d.is_sqlite else 3 * self.s.heartbeat_s
        orphans = await self.db(d.recover_orphans, self.server_id, stale)
        if orphans:
            log.warning("marked %d interrupted games incomplete: %s", len(orphans), orphans)
        team = self.s.team
        await self.db(d.put_study, self.s.default_study, self.s.default_study, team.to_dict())
        self.teams[self.s.default_study] = team
        self._tasks = [
            asyncio.create_task(run_clock(self.s.tick_s, self._tick, self.stats), name="lfg-clock"),
            asyncio.create_task(self._heartbeat(), name="lfg-heartbeat"),
            # Compiles while the server already answers; the first team waits for it.
            asyncio.create_task(self.warm(team), name="lfg-warm"),
        ]

    async def stop(self) -> None:
        """End live games as incomplete (people are credited), close sockets, stop."""
        for t in self._tasks:
            t.cancel()
        for t in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        endings = [
            self._ending(g, "incomplete", "server_shutdown", SHUTDOWN) for g in self.games.values()
        ]
        try:
            if self._pending is not None:
                p = self._pending
                await self.db(self.db_sync.commit_ticks, _dicts(p.rows), [], p.starts)
            codes = await self.db(self.db_sync.commit_ticks, [], _dicts(endings), [])
        except Exception:
            log.exception("could not record the shutdown")
            codes = {}
        for g in list(self.games.values()):
            self._finish(g, codes.get(g.id, {}), "server_shutdown", SHUTDOWN)
        for w in self.matchmaker.waiting():
            w.conn.send(error("shutdown", "The server is shutting down. Please try again later."))
            w.conn.close(1001, "server shutdown")
        self._pool.shutdown(wait=True)

    async def warm(self, team: TeamConfig) -> None:
        """Compile reset and step of a team once, in a thread (never on the clock); with
        `warm_live_view`, also the live view's graph of games of its shape."""
        await self.factory.warm(team)
        if self.s.warm_live_view:
            shape = (team.model, team.n_goals, team.n_humans + int(team.robot is not None))
            if shape not in self._live_warm:
                loop = asyncio.get_running_loop()
                self._live_warm[shape] = loop.run_in_executor(None, warm_live_graph, *shape)
            await self._live_warm[shape]

    async def _heartbeat(self) -> None:
        """Mark this server alive; with several servers, also end the games of dead ones."""
        shared = not self.db_sync.is_sqlite
        while True:
            await asyncio.sleep(self.s.heartbeat_s)
            try:
                await self.db(self.db_sync.heartbeat, self.server_id)
                if shared:
                    stale = 3 * self.s.heartbeat_s
                    await self.db(self.db_sync.recover_orphans, self.server_id, stale)
            except Exception:
                log.exception("heartbeat failed")

    async def study_team(self, study: str) -> TeamConfig | None:
        if study not in self.teams:
            row = await self.db(self.db_sync.study, study)
            if row is None:
                return None
            self.teams[study] = TeamConfig.from_dict(row["team"])
        return self.teams[study]

    # ---- the tick ----------------------------------------------------------------------

    async def _tick(self, now: float) -> None:
        # A failed write is retried before anything else moves: nothing unsaved is shown.
        if self._pending is not None and not await self._commit(self._pending):
            return
        await self.matchmaker.expire(now)
        batch = TickBatch()
        wall = time.time()
        for g in list(self.games.values()):
            if g.absent:
                if now - (g.paused_since or now) > self.s.grace_s:
                    left = [g.seats[s] for s in g.absent]
                    batch.endings.append(
                        self._ending(
                            g,
                            "incomplete",
                            "participant_left",
                            "A teammate left, so the game ended early.",
                            left=left,
                        )
                    )
                continue
            if now < g.go_at:
                continue
            if g.phase == "countdown":
                g.phase = "playing"
                batch.starts.append(g.id)
                batch.sends.append((g, {"type": "start", "t": g.t}))
            row, done, captured = self._step(g, wall)
            if g.graph is not None:
                g.graph.update(g.pos, g.alive)
            batch.rows.append(row)
            batch.sends.append((g, {"type": "tick", "t": g.t, "pos": g.pos, "alive": g.alive}))
            if done:
                reason = "captured" if captured else "time_limit"
                message = "The game is over. Thank you!"
                batch.endings.append(self._ending(g, "complete", reason, message))
        if batch.rows or batch.endings or batch.starts:
            await self._commit(batch)

    def _step(self, g: LiveGame, wall: float) -> Stepped:
        """Step `g` once: (its tick row, whether the game is over, whether by capture)."""
        return step_game(g, wall)

    async def _commit(self, batch: TickBatch) -> bool:
        """Write a tick batch; on success deliver its messages, else keep it pending."""
        try:
            codes = await self.db(
                self.db_sync.commit_ticks, _dicts(batch.rows), _dicts(batch.endings), batch.starts
            )
        except Exception:
            if self.storage_ok:
                log.exception("database write failed; games pause until it recovers")
                for g in {id(g): g for g, _ in batch.sends}.values():
                    g.broadcast(
                        {"type": "paused", "message": "Server storage problem; please wait."}
                    )
            self.storage_ok = False
            self._pending = batch
            return False
        self._pending = None
        self.storage_ok = True
        self.stats.rows += len(batch.rows)
        for g, msg in batch.sends:
            g.broadcast(msg)
        for e in batch.endings:
            g = self.games.get(e.game_id)
            if g is not None:
                self._finish(g, codes.get(g.id, {}), e.reason, e.message)
        return True

    def _ending(
        self, g: LiveGame, status: str, reason: str, message: str, left: list[int] | None = None
    ) -> Ending:
        credit = self.s.credit_partner_left
        return Ending.of(g.id, status, reason, message, left or (), credit)

    def _finish(self, g: LiveGame, codes: dict[int, dict], reason: str, message: str) -> None:
        """Tell each person how the game ended (with their code) and forget the game."""
        self.games.pop(g.id, None)
        g.finish(codes, reason, message)

    # ---- participants ------------------------------------------------------------------

    async def hello(self, conn: Conn, msg: Hello) -> None:
        p = await self.db(self.db_sync.participant_by_token, hash_token(msg.token))
        if p is None:
            conn.send(error("unknown_token", "Unknown participant token; join again."))
            conn.close(CLOSE_POLICY, "unknown token")
            return
        conn.pid, conn.study = p["id"], p["study_id"]
        status = p["status"]
        if status in (dbm.P_DONE, dbm.P_LEFT):
            conn.send(
                end_message(
                    "finished",
                    p["message"] or "You have finished this study.",
                    p["completion_code"],
                    complete=status == dbm.P_DONE,
                )
            )
            conn.close(1000, "finished")
            return
        if status == dbm.P_PLAYING:
            g = self.games.get(p["game_id"])
            if g is None or g.seats.get(p["slot"]) != p["id"]:
                conn.send(
                    error("game_unavailable", "Your game is not running on this server any more.")
                )
                conn.close(CLOSE_POLICY, "game unavailable")
                return
            now = asyncio.get_running_loop().time()
            seat(conn, g, p["slot"], now, self.s.countdown_s)
            return
        team = await self.study_team(conn.study)
        if team is None:
            conn.send(error("unknown_study", "This study no longer exists."))
            conn.close(CLOSE_POLICY, "unknown study")
            return
        if status == dbm.P_TIMEOUT:
            await self.db(self.db_sync.set_participant, p["id"], status=dbm.P_LOBBY)
        await self.matchmaker.join(conn, team)

    def keys(self, conn: Conn, msg: Keys) -> None:
        g, slot = conn.game, conn.slot
        if g is None or slot is None or g.phase == "ended":
            return  # keys held in the lobby mean nothing yet
        g.keys[slot] = (msg.action(), msg.bits(), msg.seq)

    def ping(self, conn: Conn, msg: Ping) -> None:
        conn.send({"type": "pong", "seq": msg.seq})

    def detach(self, conn: Conn) -> None:
        """The socket closed: leave the lobby, or pause the game for the grace period."""
        self.matchmaker.leave(conn)
        unseat(conn, asyncio.get_running_loop().time(), self.s.grace_s)

    async def _record_lobby_timeout(self, pid: int) -> None:
        await self.db(self.db_sync.set_participant, pid, status=dbm.P_TIMEOUT)

    async def _start_game(self, study: str, team: TeamConfig, ws: list[Waiter]) -> None:
        """A new game for a team of waiters: leaders, state, its record, its seats."""
        await self.warm(team)
        counts = await self.db(self.db_sync.leader_counts, study)
        index, leader = assign_leaders(counts, team, self.rng)
        seed = self.rng.getrandbits(31)
        loop = asyncio.get_running_loop()
        new = self.factory.new(team, seed, leader[: team.n_humans])
        slots = draw_slots(team, self.rng)
        seats = {slot: w.pid for slot, w in zip(slots, ws, strict=True)}
        pos0 = np.asarray(new.state.agent_pos[..., 0]).tolist()
        goals = np.asarray(new.state.goal_pos[..., 0]).tolist()
        gid = await self.db(
            self.db_sync.create_game,
            study_id=study,
            server_id=self.server_id,
            config=new.config.to_dict(),
            team=team.to_dict(),
            kinds=team.kinds(),
            leader=leader.tolist(),
            leader_index=index,
            seed=seed,
            agent_pos0=pos0,
            goal_pos=goals,
            tick_rate=self.s.tick_rate,
            task=new.task,
            seats=[(pid, slot) for slot, pid in seats.items()],
        )
        now = loop.time()
        g = LiveGame(
            id=gid,
            study=study,
            team=team,
            config=new.config,
            kinds=team.kinds(),
            leader=leader,
            seats=seats,
            state=new.state,
            hstate=new.hstate,
            rstate=new.rstate,
            key=new.key,
            humans=new.humans,
            robot=new.robot,
            go_at=now + self.s.countdown_s,
            pos=pos0,
            goals=goals,
            alive=[True] * new.config.n_goals,
        )
        self.games[gid] = g
        seat_team(g, slots, ws, now)

    # ---- the researcher's live view ----------------------------------------------------

    def live_games(self) -> list[dict[str, Any]]:
        """The games being played or counted down, newest first."""
        return [live_summary(g) for g in sorted(self.games.values(), key=lambda g: -g.id)]

    async def live(self, game_id: int) -> dict[str, Any] | None:
        """One live game as the researcher sees it: positions, the leader-follower graph
        (started on the first call, in a thread: its first update compiles) and the
        robot's target. None if no such game is live."""
        g = self.games.get(game_id)
        return None if g is None else await watch(g)

    def snapshot(self) -> dict[str, Any]:
        out = self.stats.snapshot()
        out.update(
            server_id=self.server_id,
            live_games=len(self.games),
            waiting=len(self.matchmaker.waiting()),
            storage_ok=self.storage_ok,
            tick_rate=self.s.tick_rate,
        )
        return out


def _dicts(records: list[TickRow] | list[Ending]) -> list[dict[str, Any]]:
    return [r.to_dict() for r in records]
