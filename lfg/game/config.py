"""Game settings: counts and rules are structure, distances and speeds traced parameters.

A `GameConfig` is a settings pytree (`lfg.game.params`): its float fields are parameters
(a plain value compiles in as a constant, `traced(config)` makes them arrays so that one
program serves every value), the rest is structure. A body radius of 0 is structure too:
bodies off is another program, bodies of any size are one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

from lfg.errors import LfgError, check_int
from lfg.game.params import settings_pytree

END_ON = ("first", "all")


@settings_pytree(switches=("body_radius",))
@dataclass(frozen=True)
class GameConfig:
    """Rules and sizes of one pursuit-evasion game (paper Sec. II and Sec. V "Task setup").

    Agents are indexed humans first, then the robot (if any) last.

    Attributes:
        n_humans: number of human (or simulated-human) pursuers, >= 1 (robot excluded).
        n_goals: number of stationary evaders ("goals"), >= 1.
        has_robot: whether one robot agent is added after the humans.
        canvas: side of the square plane; positions stay in [0, canvas]. Paper: 500.
        human_speed: units a human moves per step. Paper: 1.
        robot_speed: units the robot moves per step. Paper: 5.
        capture_radius: an agent "collides" with a goal within this distance. Our choice
            (the paper gives none): 20 units, see docs/game.md.
        capture_count: agents needed within `capture_radius` at the same time to capture a
            goal; None means all agents (data collection, paper Sec. III-A). Paper Sec. V-B:
            n - 2 (use `GameConfig.for_task`).
        robot_captures: whether the robot counts towards `capture_count`.
        end_on: "first": the episode ends at the first capture; "all": when every goal is
            captured. Either way it ends at `max_steps`. Default "first" (docs/game.md).
        max_steps: time limit. Paper: 1000.
        body_radius: every agent is a disc of this radius; a move into another agent's
            body is not made (`lfg.game.bodies`). 0 turns bodies off. Default 3: the contact
            distance 2 * 3 = 6 exceeds the 5.6 units at which a neighbour's repulsion
            balances a goal's full pull in the default human field, so no agent can stand
            close enough to a human to push it back off its way (docs/game.md).
        min_separation: minimum distance between any two entities at reset.
        margin: entities start at least this far from the canvas edge.
    """

    n_humans: int = 2
    n_goals: int = 2
    has_robot: bool = False
    canvas: float = 500.0
    human_speed: float = 1.0
    robot_speed: float = 5.0
    capture_radius: float = 20.0
    capture_count: int | None = None
    robot_captures: bool = True
    end_on: Literal["first", "all"] = "first"
    max_steps: int = 1000
    body_radius: float = 3.0
    min_separation: float = 40.0
    margin: float = 20.0

    def __post_init__(self) -> None:
        # Stored as plain ints: a NumPy integer would not serialise (`to_dict`).
        for name in ("n_humans", "n_goals", "max_steps"):
            object.__setattr__(self, name, check_int(getattr(self, name), name))
        if not self.canvas > 0:
            raise LfgError("canvas", f"must be > 0, got {self.canvas!r}")
        for name in ("human_speed", "robot_speed", "capture_radius"):
            if not getattr(self, name) > 0:
                raise LfgError(name, f"must be > 0, got {getattr(self, name)!r}")
        if self.capture_count is not None and not (1 <= self.capture_count <= self.n_agents):
            raise LfgError(
                "capture_count",
                f"must be None (all agents) or in 1..{self.n_agents}, got {self.capture_count!r}",
            )
        if self.end_on not in END_ON:
            raise LfgError("end_on", f"must be one of {END_ON}, got {self.end_on!r}")
        if not (isinstance(self.body_radius, int | float) and 0 <= self.body_radius < 50):
            raise LfgError("body_radius", f"must be in [0, 50), got {self.body_radius!r}")
        if self.min_separation < 0 or self.margin < 0 or 2 * self.margin >= self.canvas:
            raise LfgError("margin", "need min_separation >= 0 and 0 <= margin < canvas / 2")

    @property
    def n_agents(self) -> int:
        """Humans plus the robot."""
        return self.n_humans + int(self.has_robot)

    @property
    def robot_index(self) -> int:
        """Agent index of the robot, or -1 when there is none."""
        return self.n_humans if self.has_robot else -1

    @property
    def n_entities(self) -> int:
        """Agents plus goals: the number of leader columns."""
        return self.n_agents + self.n_goals

    @property
    def needed(self) -> int:
        """Agents needed at once to capture a goal."""
        return self.n_agents if self.capture_count is None else self.capture_count

    @classmethod
    def for_task(cls, n_players: int, n_goals: int, **overrides: Any) -> GameConfig:
        """The paper's Sec. V setup: n players = (n - 1) humans + 1 robot, n - 2 to capture.

        The robot does not count towards a capture (`robot_captures=False`): with it
        counting, a robot parked on a goal would end a 3-player game at once, and the
        paper's to_farthest_goal baseline (which does just that) would not last as long as
        the random one (Table II: 132.8 vs 129.2 steps). See docs/game.md.
        """
        if not isinstance(n_players, int) or n_players < 2:
            raise LfgError("players", f"a robot task needs >= 2 players, got {n_players!r}")
        kw: dict[str, Any] = dict(
            n_humans=n_players - 1,
            n_goals=n_goals,
            has_robot=True,
            capture_count=max(1, n_players - 2),
            robot_captures=False,
        )
        kw.update(overrides)
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GameConfig:
        known = set(cls.__dataclass_fields__)
        unknown = set(d) - known
        if unknown:
            raise LfgError("config", f"unknown keys {sorted(unknown)}; allowed {sorted(known)}")
        return cls(**d)
