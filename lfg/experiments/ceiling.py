"""The influence ceiling: how far can any robot of a library move a cell's outcome?

    lfg evaluate ceiling --cells adversarial:4:2 cooperative:4:3 --games 90

plays a library of robots on the same games of a cell (the reproduction's seeds, seed +
100 n + m) and reports, beside each robot's own mean, the *hindsight* best and worst per
game: the game time (adversarial) or success (cooperative) a robot would get if it could
pick, in each game, the library member that did best there. The default humans are
deterministic, so this is what a planner that knew the humans exactly (their rules and
hidden state) could get by choosing among the library at the start. It bounds what a
planner that picks among these behaviours can hope for, and `changed` (the share of games
in which the library's members do not all agree) says how often the robot matters at all.

The library (`robot_library`): every registered policy of the task that needs no model,
lead_from_ahead with other lead-macro settings, and `wanderers` robots that walk to random
waypoints (`lfg.planning.wander`); `rows` adds named policies (LFG rows, with a model).
"""

from __future__ import annotations

import itertools
from typing import Any

import jax
import numpy as np

from lfg.errors import LfgError, check_int
from lfg.experiments.stats import summarize, summarize_rate
from lfg.game.params import is_settings, structure

# lead_from_ahead's macro (`LeadMacro`) at other settings: the default is turn 0.5, 12 ahead.
LEAD_TURNS = (0.25, 0.5, 1.0)
LEAD_DISTANCES = (8.0, 12.0, 18.0)


def robot_library(
    kind: str,
    wanderers: int = 20,
    lead_variants: bool = True,
    rows: tuple[str, ...] = (),
    model: Any = None,
) -> dict[str, Any]:
    """Named robot policies for a task: the model-free registry rows, lead-macro variants
    and `wanderers` random-waypoint robots (seeds 0..wanderers-1); `rows` are added by name
    (LFG rows need `model`)."""
    from lfg.planning.lead_robot import LeadRobot
    from lfg.planning.plan_lead import LeadMacro
    from lfg.planning.registry import make_policy, policy_names, policy_spec
    from lfg.planning.wander import WanderRobot

    check_int(wanderers, "wanderers", 0)
    lib = {n: make_policy(n, kind) for n in policy_names(kind) if not policy_spec(n).needs_model}
    lib.pop("wander", None)  # played below, one per seed
    if lead_variants and "lead_from_ahead" in lib:
        base = LeadMacro()
        for turn, dist in itertools.product(LEAD_TURNS, LEAD_DISTANCES):
            if (turn, dist) != (base.turn, base.distance):
                macro = LeadMacro(distance=dist, turn=turn)
                lib[f"lead_from_ahead[turn={turn},distance={dist:g}]"] = LeadRobot(macro=macro)
    for s in range(wanderers):
        lib[f"wander[seed={s}]"] = WanderRobot(seed=s)
    for name in rows:
        if name in lib:
            raise LfgError("rows", f"{name!r} is already in the library")
        lib[name] = make_policy(name, kind, model)
    return lib


def influence_ceiling(
    cell: Any, library: dict[str, Any], humans: Any = None, progress: bool = False
) -> dict[str, Any]:
    """Every robot of `library` on the same games of `cell` (`tasks.CellSpec`); humans: as
    `tasks.run_cell` takes them; progress: a progress bar over the robots.

    Returns the cell, each robot's summary, the hindsight best and worst (per game, over
    the library) with their summaries, the best robot, `changed` (share of games whose
    outcome differs between robots) and, cooperative, the shares of games that no robot
    and that every robot wins.
    """
    from tqdm.auto import tqdm

    from lfg.experiments.tasks import run_cell

    if len(library) < 2:
        raise LfgError("library", f"needs at least 2 robots, got {len(library)}")
    out = {}
    names = tqdm(library, desc=f"{cell.kind}:{cell.n_players}:{cell.n_goals}", disable=not progress)
    program = None
    for name in names:  # one at a time for the bar; every robot plays the cell's same games
        robot = library[name]
        # XLA:CPU maps memory for every compiled program: a few hundred in one process
        # exhaust the kernel's map count (vm.max_map_count, 65530 here) and compiling
        # fails. A robot with settings (`wander`) shares its structure's program with the
        # next one of that structure; any other robot compiles its own.
        mine = (type(robot), structure(robot)) if is_settings(robot) else name
        if program is not None and mine != program:
            jax.clear_caches()
        program = mine
        out.update(run_cell(cell, {name: robot}, humans=humans))
    jax.clear_caches()
    coop = cell.kind == "cooperative"
    metric = "success" if coop else "game_time"
    x = {k: np.asarray(getattr(v, metric), np.float64) for k, v in out.items()}
    stack = np.stack(list(x.values()))  # (robots, games)
    best, worst = stack.max(0), stack.min(0)
    summ = (lambda v: summarize_rate(v.astype(bool))) if coop else summarize
    key = "rate" if coop else "mean"
    rows = {k: summ(v) for k, v in x.items()}
    top = max(rows, key=lambda k: rows[k][key])
    res = {
        "kind": cell.kind,
        "n": cell.n_players,
        "m": cell.n_goals,
        "games": cell.n_games,
        "seed": cell.seed,
        "metric": metric,
        "rows": rows,
        "best_row": top,
        "hindsight_best": summ(best),
        "hindsight_worst": summ(worst),
        "changed": float((best != worst).mean()),
    }
    if coop:
        res["no_robot_wins"] = float((best == 0).mean())
        res["every_robot_wins"] = float((worst == 1).mean())
    return res


def format_ceiling(res: dict[str, Any], top: int = 8) -> str:
    """Markdown: the hindsight bounds and the `top` best robots of one cell."""
    key = "rate" if res["metric"] == "success" else "mean"

    def v(s: dict) -> str:
        return f"{s['rate']:.3f}" if key == "rate" else f"{s['mean']:.1f} ± {s['std']:.1f}"

    lines = [
        f"{res['kind']} {res['n']}:{res['m']} ({res['games']} games, seed {res['seed']}, "
        f"{len(res['rows'])} robots; {res['metric']})",
        "",
        "| robot | value |",
        "|---|---|",
        f"| hindsight best (per game, over the library) | {v(res['hindsight_best'])} |",
    ]
    ranked = sorted(res["rows"], key=lambda k: -res["rows"][k][key])
    lines += [f"| {k} | {v(res['rows'][k])} |" for k in ranked[:top]]
    lines.append(f"| hindsight worst | {v(res['hindsight_worst'])} |")
    tail = f"The robot's choice changes the outcome in {100 * res['changed']:.0f}% of the games"
    if "no_robot_wins" in res:
        tail += (
            f"; no robot succeeds in {100 * res['no_robot_wins']:.0f}% and every robot in "
            f"{100 * res['every_robot_wins']:.0f}%"
        )
    return "\n".join(lines + ["", tail + "."])


def plot_ceiling(results: list[dict[str, Any]], path: Any) -> None:
    """One panel per cell: every robot's mean (dots, best first) between the hindsight
    worst and best (lines). Written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lfg.fileio import atomic_write

    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 3.4), squeeze=False)
    for ax, res in zip(axes[0], results, strict=True):
        key = "rate" if res["metric"] == "success" else "mean"
        vals = sorted((s[key] for s in res["rows"].values()), reverse=True)
        ax.plot(range(len(vals)), vals, "o", ms=3, color="tab:blue", label="each robot")
        for name, style in (("hindsight_best", "-"), ("hindsight_worst", "--")):
            ax.axhline(res[name][key], ls=style, color="tab:red", label=name.replace("_", " "))
        ax.set_title(f"{res['kind']} {res['n']}:{res['m']}")
        ax.set_xlabel("robots, best first")
        ax.set_ylabel("success rate" if key == "rate" else "game time (steps)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)
