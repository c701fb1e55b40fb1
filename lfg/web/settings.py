"""Typed settings of the browser-game server and of one study's team."""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from lfg.errors import LfgError, check_int
from lfg.game.config import GameConfig

# A study id appears in URLs and file names: keep it to a safe alphabet.
STUDY_ID_RE = re.compile(r"^[A-Za-z0-9_-]{1,40}$")
# GameConfig fields a team sets itself (the rest can be overridden through `game`).
_TEAM_OWNED = {"n_humans", "n_goals", "has_robot", "max_steps"}
# Robot names of earlier versions of the web layer -> the registry's names.
_RENAMED = {"to_one_player": "to_one_pursuer"}
# The paper's Sec. V tasks: the team captures a goal together, the robot has its own aim.
TEAM_TASKS = ("adversarial", "cooperative")


@dataclass(frozen=True)
class TeamConfig:
    """Who plays one game of a study, and the game's rules.

    Attributes:
        people: real participants per game (browsers), >= 1. Paper Sec. III-A: 2.
        sim_humans: simulated humans added after the people.
        sim_model: simulated-human model name (see `lfg.web.robots.SIM_HUMANS`).
        humans: the human-model preset or JSON file the simulated humans are built from
            (`lfg.humans.presets`); its body radius is the game's unless `game` sets one.
        robot: robot policy name (`lfg.planning.policy_names()`: the same names as in the
            experiments and the CLI), or None for no robot.
        robot_task: what the robot is asked to do (`lfg.planning.task.TASK_KINDS`): "free",
            "adversarial", "cooperative" (g* drawn per game, known only to the robot) or
            "edge" (a target human drawn per game). The adversarial and cooperative tasks
            play under the paper's capture rule (Sec. V-B: n - 2 agents of the n players,
            robot included in n, and the robot does not capture) unless `game` sets it.
        model: the leadership model of an LFG robot: a shipped model ("2p", "3p", "real") or a
            checkpoint path. Paper Sec. V: the 3-player model.
        n_goals: goals per game.
        max_steps: time limit in game steps. Paper: 1000.
        game: further `GameConfig` fields (e.g. {"capture_radius": 25.0}).
    """

    people: int = 2
    sim_humans: int = 0
    sim_model: str = "assigned"
    humans: str = "default"
    robot: str | None = None
    robot_task: str = "free"
    model: str = "3p"
    n_goals: int = 2
    max_steps: int = 1000
    game: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "people", check_int(self.people, "people"))
        object.__setattr__(self, "sim_humans", check_int(self.sim_humans, "sim_humans", 0))
        if self.people + self.sim_humans > 8:
            raise LfgError("people", "at most 8 humans (people + simulated) per game")
        from lfg.planning.registry import policy_names, policy_spec
        from lfg.planning.task import TASK_KINDS
        from lfg.web.robots import sim_model_names

        if self.sim_model not in sim_model_names():
            raise LfgError("sim_model", f"unknown {self.sim_model!r}; allowed {sim_model_names()}")
        if self.robot is not None and self.robot not in policy_names():
            raise LfgError("robot", f"unknown {self.robot!r}; allowed {policy_names()}")
        if self.robot_task not in TASK_KINDS:
            raise LfgError("robot_task", f"unknown {self.robot_task!r}; allowed {TASK_KINDS}")
        if self.robot is not None and policy_spec(self.robot).needs_model:
            spec = policy_spec(self.robot)
            if self.robot_task not in spec.tasks:
                raise LfgError(
                    "robot_task",
                    f"{self.robot} plays {list(spec.tasks)}, got {self.robot_task!r}",
                )
            from lfg.models import resolve_model_path

            resolve_model_path(self.model)  # a missing model fails now
        from lfg.humans.presets import load_humans

        load_humans(self.humans)  # a bad preset name or file fails now
        bad = set(self.game) & _TEAM_OWNED
        if bad:
            raise LfgError("game", f"{sorted(bad)} are set by the team fields, not `game`")
        self.game_config()  # validates the rules now, not at the first game

    @property
    def n_humans(self) -> int:
        return self.people + self.sim_humans

    @property
    def played_task(self) -> str:
        """The task the games play: `robot_task` with a robot, else "free"."""
        return self.robot_task if self.robot is not None else "free"

    def game_config(self) -> GameConfig:
        """The `GameConfig` of every game of this team."""
        from lfg.humans.presets import load_humans

        rules: dict[str, Any] = {}
        if self.robot is not None and self.robot_task in TEAM_TASKS:
            # Sec. V-B: n players (robot included), n - 2 to capture, the robot never counts.
            rules = {"capture_count": max(1, self.n_humans - 1), "robot_captures": False}
        try:
            config = GameConfig(
                n_humans=self.n_humans,
                n_goals=self.n_goals,
                has_robot=self.robot is not None,
                max_steps=self.max_steps,
                **{**rules, **self.game},
            )
        except TypeError as e:  # an unknown GameConfig field
            raise LfgError("game", str(e)) from None
        return config if "body_radius" in self.game else load_humans(self.humans).game(config)

    def kinds(self) -> list[str]:
        """Agent kinds in index order: "person", "sim", then "robot"."""
        k = ["person"] * self.people + ["sim"] * self.sim_humans
        return k + (["robot"] if self.robot is not None else [])

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TeamConfig:
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise LfgError("team", f"unknown keys {sorted(unknown)}; allowed {sorted(known)}")
        if d.get("robot") in _RENAMED:  # studies stored before the names were unified
            d = {**d, "robot": _RENAMED[d["robot"]]}
        return cls(**d)


@dataclass(frozen=True)
class Settings:
    """Settings of one server process.

    Attributes:
        db_url: SQLAlchemy URL: sqlite:///path (WAL) or postgresql://...
        host, port: where to listen (nothing listens beyond `host`).
        tick_rate: game steps per second (authoritative server clock).
        team: the default study's team.
        default_study: id of the study a participant joins without `?study=`.
        lobby_timeout_s: a participant waits at most this long for a team.
        countdown_s: countdown before play (and before play resumes after a reconnect).
        grace_s: a disconnected participant may return within this long; the game pauses.
        admin_token: bearer token of the admin endpoints ("" = generate one at start).
        max_message_bytes: largest WebSocket text message accepted.
        max_http_body_bytes: largest HTTP request body accepted.
        messages_per_s, message_burst: per-connection token bucket for WebSocket messages.
        joins_per_s, join_burst: per-client-address token bucket for new participants.
        credit_partner_left: participants whose teammate left still get a completion code.
        replay_data: Parquet datasets (e.g. simulated) offered on the replay page.
        models: leadership-model checkpoints offered on the replay page.
        heartbeat_s: how often this server marks itself alive in the database.
        server_id: this process's id in the database ("" = random).
        warm_live_view: also compile the live view's leader-follower graph for each team
            before its first game, so a researcher who watches sees arrows at once (a game
            shorter than that compile would otherwise end before its first graph).
    """

    db_url: str = "sqlite:///lfg.sqlite"
    host: str = "127.0.0.1"
    port: int = 8000
    tick_rate: float = 15.0
    team: TeamConfig = field(default_factory=TeamConfig)
    default_study: str = "default"
    lobby_timeout_s: float = 120.0
    countdown_s: float = 3.0
    grace_s: float = 30.0
    admin_token: str = ""
    max_message_bytes: int = 1024
    max_http_body_bytes: int = 16384
    messages_per_s: float = 40.0
    message_burst: int = 80
    joins_per_s: float = 2.0
    join_burst: int = 20
    credit_partner_left: bool = True
    replay_data: tuple[str, ...] = ()
    models: tuple[str, ...] = ()
    heartbeat_s: float = 5.0
    server_id: str = ""
    warm_live_view: bool = True

    def __post_init__(self) -> None:
        if not 1.0 <= self.tick_rate <= 120.0:
            raise LfgError("tick_rate", f"must be in [1, 120] ticks/s, got {self.tick_rate!r}")
        if not STUDY_ID_RE.match(self.default_study):
            raise LfgError("study", f"ids use A-Z a-z 0-9 _ - (1-40), got {self.default_study!r}")
        for name in ("lobby_timeout_s", "grace_s", "heartbeat_s"):
            if not getattr(self, name) > 0:
                raise LfgError(name, f"must be > 0, got {getattr(self, name)!r}")
        if self.countdown_s < 0:
            raise LfgError("countdown_s", f"must be >= 0, got {self.countdown_s!r}")
        if not 0 <= self.port <= 65535:
            raise LfgError("port", f"must be in 0..65535, got {self.port!r}")
        if self.max_message_bytes < 64 or self.max_http_body_bytes < 256:
            raise LfgError("max_message_bytes", "limits this small would refuse valid messages")
        if self.messages_per_s <= 0 or self.message_burst < 1:
            raise LfgError("messages_per_s", "rate limits must be positive")
        if self.joins_per_s <= 0 or self.join_burst < 1:
            raise LfgError("joins_per_s", "rate limits must be positive")
        if self.admin_token and len(self.admin_token) < 8:
            raise LfgError("admin_token", "must be at least 8 characters")

    @property
    def tick_s(self) -> float:
        return 1.0 / self.tick_rate
