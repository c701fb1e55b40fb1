"""`lfg reproduce`: every result of the paper, side by side with the paper's numbers.

Sections (each cached as DIR/sections/NAME.json, so a re-run resumes finished parts):
training (Fig. 5), table1 (Table I), real (ETH/UCY scenes), fig7 (edge task),
tables (Tables II-IV and Fig. 8), animations (Fig. 9-10 style GIFs). Then DIR/report.md,
DIR/report.html and DIR/results.json.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lfg.errors import LfgError, check_int
from lfg.experiments import paper
from lfg.fileio import atomic_write

SECTIONS = (
    "training",
    "table1",
    "real",
    "fig7",
    "tables",
    "ablations",
    "claims",
    "sensitivity",
    "transfer",
    "animations",
)
# Run only when asked for (--only NAME): "sensitivity" (the human-model sweeps, about an
# hour) and "transfer" (leave-one-scene-out fine-tuning on ETH/UCY, about 5 minutes).
OPT_IN_SECTIONS = ("sensitivity", "transfer")
DEFAULT_SECTIONS = tuple(s for s in SECTIONS if s not in OPT_IN_SECTIONS)
# Our robot policies, played beside the paper's rows on the same games (Tables II-IV,
# Fig. 7 and the claims), each in the tasks its registry entry names: the planners that
# predict responses (docs/planning.md) and the edge task's scripted leader.
EXTRA_ROWS = ("LFG_plan_closest", "LFG_plan_edge", "lead_from_ahead")


@dataclass(frozen=True)
class Sizes:
    """Sample sizes of a run (paper: the full sizes)."""

    train_games: int = 15000
    table1_games: int = 200
    table1_stride: int = 5
    table1_players: tuple[int, ...] = (3, 4, 5)  # test sets of Table I (rows of other n dropped)
    fig7_tasks: int = 10
    adversarial_games: int = 50
    cooperative_games: int = 100
    table2_players: tuple[int, ...] = (3, 4, 5, 6)
    table3_goals: tuple[int, ...] = (1, 2, 3, 4)
    table4_goals: tuple[int, ...] = (2, 3, 4, 5, 6)
    real_window: float = 60.0
    real_max_games: int | None = None
    real_scenes: tuple[str, ...] | None = None
    max_steps: int = 1000
    claims_adversarial_games: int = 30
    claims_cooperative_games: int = 60
    claims_edge_tasks: int = 4
    claims_presets: tuple[str, ...] = ("default", "paper-literal", "v1", "noisy")
    sweeps: tuple[str, ...] | None = None  # None: every setting of `claims.SWEEPS`


QUICK = Sizes(
    train_games=2000,
    table1_games=16,
    table1_stride=25,
    fig7_tasks=4,
    adversarial_games=8,
    cooperative_games=16,
    table2_players=(3, 4),
    table3_goals=(1, 2),
    table4_goals=(2,),
    real_max_games=1,
    claims_adversarial_games=6,
    claims_cooperative_games=8,
    claims_edge_tasks=2,
)


@dataclass(frozen=True)
class ReproduceConfig:
    """What `lfg reproduce` runs.

    Attributes:
        out: output folder. quick: small sizes and the shipped models (make demo).
        use_shipped_model: skip training, use the models inside the package.
        recipe: training recipe when training ("cpu" or "paper", see docs/model.md).
        backend: "auto" (two processes on a machine with 2+ cores, else "local"),
            "local", "process" or "ray"; ray_address: a Ray cluster to join (None: local).
        horizon: the planner's k. seed: the base seed of every section.
        eth_ucy: folder of ETH/UCY scenes (None: the scenes shipped in lfg/scenes).
        humans: the human-model preset or JSON file every simulated human is built from.
        cells: play only these cells in the tables section ("kind:n:m", e.g.
            "adversarial:4:2"); None: every cell of Tables II-IV.
        games: games per table cell (None: the sizes' 50 adversarial / 100 cooperative).
        compile_cache: folder of JAX's persistent compilation cache, shared by the run's
            processes and later runs ("default": `compile_cache.default_cache_dir()`;
            None: off). Results do not depend on it.
        xla_opt_level: XLA's backend (LLVM) optimisation level for the run's worker
            processes (0-3; None: leave `XLA_FLAGS` as it is). 1 compiles about 25 %
            faster than XLA's default 2 and gives the same numbers (docs/reproduction.md).
        extra_rows: robot policies of ours (registry names) played beside the paper's rows
            on the same games, each in the tasks it is registered for: Tables II-IV for
            adversarial/cooperative ones, Fig. 7 for edge ones, and the claims (default
            `EXTRA_ROWS`; () plays the paper's rows only).
    """

    out: Path
    quick: bool = False
    use_shipped_model: bool = False
    recipe: str = "cpu"
    backend: str = "local"
    ray_address: str | None = None
    horizon: int = 20
    seed: int = 0
    eth_ucy: Path | None = None
    humans: str = "default"
    cells: tuple[str, ...] | None = None
    games: int | None = None
    sizes_override: Sizes | None = None
    compile_cache: str | None = "default"
    xla_opt_level: int | None = 1
    extra_rows: tuple[str, ...] = EXTRA_ROWS

    def __post_init__(self) -> None:
        from lfg.experiments.backend import BACKENDS
        from lfg.humans.presets import load_humans

        load_humans(self.humans)  # a bad preset or file fails before anything runs
        if self.backend not in BACKENDS:
            raise LfgError("backend", f"unknown backend {self.backend!r}; allowed {list(BACKENDS)}")
        if self.cells is not None:
            parse_cells(self.cells)
        if self.games is not None:
            object.__setattr__(self, "games", check_int(self.games, "games"))
        from lfg.experiments.compile_cache import check_opt_level

        check_opt_level(self.xla_opt_level)
        check_extra_rows(self.extra_rows)

    def rows_for(self, kind: str) -> tuple[str, ...]:
        """The extra rows registered for task `kind` ("adversarial", "cooperative", "edge")."""
        from lfg.planning.registry import policy_spec

        return tuple(p for p in self.extra_rows if kind in policy_spec(p).tasks)

    @property
    def preset(self):
        from lfg.humans.presets import load_humans

        return load_humans(self.humans)

    @property
    def sizes(self) -> Sizes:
        if self.sizes_override is not None:
            return self.sizes_override
        return QUICK if self.quick else Sizes()

    @property
    def shipped(self) -> bool:
        return self.quick or self.use_shipped_model

    def fingerprint(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("out")
        d.pop("backend")  # results do not depend on where they ran
        d.pop("ray_address")
        d.pop("sizes_override")
        d.pop("compile_cache")  # where compiled programs are kept, not what they compute
        d.pop("xla_opt_level")  # how hard XLA optimises them: the same numbers (tested)
        d["eth_ucy"] = str(self.eth_ucy)
        d["sizes"] = asdict(self.sizes)
        d["humans"] = self.preset.to_dict()
        return d


TASK_CELL_KINDS = ("adversarial", "cooperative")


def check_extra_rows(rows: tuple[str, ...]) -> None:
    """Refuse extra rows that are not registered robot policies, or that are the paper's."""
    from lfg.planning.registry import policy_names, policy_spec

    paper_rows = set(paper.ADVERSARIAL_POLICIES + paper.COOPERATIVE_POLICIES + ("LFG_edge",))
    for name in rows:
        if name not in policy_names():
            raise LfgError("extra_rows", f"unknown robot policy {name!r}; allowed {policy_names()}")
        if name in paper_rows:
            raise LfgError("extra_rows", f"{name!r} is one of the paper's rows, played anyway")
        if not {"adversarial", "cooperative", "edge"} & set(policy_spec(name).tasks):
            raise LfgError("extra_rows", f"{name!r} is not registered for any task of the paper")
    if len(set(rows)) != len(rows):
        raise LfgError("extra_rows", f"names a policy twice: {list(rows)}")


def parse_cells(specs: tuple[str, ...]) -> list[tuple[str, int, int]]:
    """("kind:n:m", ...) -> [(kind, n players, m goals), ...], validated."""
    out = []
    for spec in specs:
        parts = spec.split(":")
        try:
            kind, n, m = parts[0], int(parts[1]), int(parts[2])
            if len(parts) != 3:
                raise ValueError
        except (ValueError, IndexError):
            raise LfgError(
                "cells", f"{spec!r} is not KIND:N:M (e.g. adversarial:4:2, cooperative:4:3)"
            ) from None
        if kind not in TASK_CELL_KINDS:
            raise LfgError("cells", f"{spec!r}: kind must be one of {list(TASK_CELL_KINDS)}")
        if not 3 <= n <= 8:
            raise LfgError("cells", f"{spec!r}: players n must be in 3..8 (robot included)")
        if not 1 <= m <= 8:
            raise LfgError("cells", f"{spec!r}: goals m must be in 1..8")
        out.append((kind, n, m))
    return out


def _fmt(x: float | None, nd: int = 2) -> str:
    return "—" if x is None or (isinstance(x, float) and np.isnan(x)) else f"{x:.{nd}f}"


@dataclass
class Jobs:
    """A section's work as backend jobs, and how their results become the section.

    Attributes:
        calls: (fn, args) pairs; each runs as `fn(*args)` in a worker (plain values only).
        finish: the job results, in order -> the section's result.
        costs: a rough relative cost per call (None: equal); the run queues the jobs of all
            its sections together, costliest first, so both workers stay busy to the end.
    """

    calls: list[tuple[Any, tuple]]
    finish: Any
    costs: list[float] | None = None


def _timed(fn, args):
    """`fn(*args)`, its wall time in the worker and the seconds of that spent tracing,
    lowering and compiling programs (the run's per-section cost profile)."""
    from lfg.experiments.compile_clock import compile_seconds, seconds_since

    before = compile_seconds()
    t0 = time.perf_counter()
    out = fn(*args)
    wall = time.perf_counter() - t0
    return out, wall, sum(seconds_since(before).values())


class Run:
    """Shared state of one reproduction: paths, models, backend, cached sections."""

    def __init__(self, cfg: ReproduceConfig) -> None:
        self.cfg = cfg
        self.results: dict[str, Any] = {}  # sections finished (or read back) so far
        self.planned: set[str] = set()  # sections whose jobs are queued, results to come
        self.out = Path(cfg.out)
        self.sections_dir = self.out / "sections"
        self.sections_dir.mkdir(parents=True, exist_ok=True)
        self._backend = None

    @property
    def backend(self):
        if self._backend is None:
            from lfg.experiments.backend import make_backend

            self._backend = make_backend(self.cfg.backend, self.cfg.ray_address)
        return self._backend

    def close(self) -> None:
        if self._backend is not None:
            self._backend.close()

    def will_have(self, name: str) -> bool:
        """Whether section `name` is finished or queued in this run."""
        return name in self.results or name in self.planned

    def submit(self, jobs: Jobs) -> list[Any]:
        """Queue a section's jobs; returns one handle (with `result()`) per call."""
        return [self.backend.submit(_timed, fn, args) for fn, args in jobs.calls]

    def complete(self, out: dict[str, Any] | Jobs) -> dict[str, Any]:
        """A section function's result, running its jobs first if it returned `Jobs`."""
        if not isinstance(out, Jobs):
            return out
        return out.finish([h.result()[0] for h in self.submit(out)])

    def store(
        self,
        name: str,
        result: dict[str, Any],
        wall_s: float,
        job_s: list[float] | None = None,
        compile_s: list[float] | None = None,
    ) -> dict[str, Any]:
        """Save a finished section with its wall time (and its jobs' times, and the part of
        those spent compiling); returns what a resumed run reads back (tuples as lists,
        floats)."""
        result["wall_s"] = round(wall_s, 1)
        if job_s is not None:  # the section's compute, summed over its jobs' workers
            result["jobs_s"] = round(float(sum(job_s)), 1)
            result["n_jobs"] = len(job_s)
        if compile_s is not None:
            result["jobs_compile_s"] = round(float(sum(compile_s)), 1)
        result = json.loads(json.dumps(result, default=float))
        fp = json.loads(json.dumps(self.cfg.fingerprint()))  # tuples -> lists, as saved
        path = self.sections_dir / f"{name}.json"
        atomic_write(
            path, lambda p: p.write_text(json.dumps({"fingerprint": fp, "result": result}))
        )
        from tqdm.auto import tqdm

        tqdm.write(f"[{name}] done in {result['wall_s']:.0f} s")
        return result

    def saved(self, name: str) -> dict[str, Any] | None:
        """A section cached for these settings, or None."""
        path = self.sections_dir / f"{name}.json"
        fp = json.loads(json.dumps(self.cfg.fingerprint()))
        try:
            saved = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            return None
        return saved["result"] if saved.get("fingerprint") == fp else None

    def model_path(self, name: str) -> str:
        if self.cfg.shipped:
            from lfg.models import shipped_model_path

            return str(shipped_model_path(name))
        return str(self.out / "models" / f"sim{name}.eqx")


# ------------------------------------------------------------------------- sections


def section_training(run: Run) -> dict[str, Any]:
    """Fig. 5: validation accuracy against steps for the 2- and 3-player models."""
    from lfg.model.checkpoint import load_model

    out: dict[str, Any] = {"models": {}}
    if not run.cfg.shipped:
        from lfg.data.simulate import simulate_dataset
        from lfg.game.config import GameConfig
        from lfg.model.recipes import recipe
        from lfg.model.train import train

        preset = run.cfg.preset
        for name, players in (("2p", 2), ("3p", 3)):
            ds = simulate_dataset(
                players,
                2,
                run.cfg.sizes.train_games,
                run.cfg.seed,
                config=preset.game(GameConfig(n_humans=players, n_goals=2)),
                humans=preset.assigned(),
                progress=True,
            )
            path = Path(run.model_path(name))
            path.parent.mkdir(parents=True, exist_ok=True)
            train([ds], recipe(run.cfg.recipe), path, progress=True, resume=True)
    for name in ("2p", "3p"):
        m = load_model(run.model_path(name))
        hist = m.info.get("history", [])
        out["models"][name] = {
            "path": run.model_path(name),
            "val_acc": hist[-1]["val_acc"] if hist else None,
            "steps": m.info.get("step"),
            "train_wall_s": m.info.get("wall_s"),
            "history": [{"step": h["step"], "val_acc": h["val_acc"]} for h in hist],
        }
    from lfg.experiments.figures import plot_fig5

    plot_fig5(out["models"], run.out / "fig5.png")
    return out


def _test_set(players: int, n_goals: int, games: int, seed: int, preset: Any = None):
    """`games` test games of `players` players and `n_goals` goals (seed
    `seed + 1000 * players + n_goals`), played by the assigned-leader humans of `preset`."""
    from lfg.data.simulate import simulate_dataset
    from lfg.game.config import GameConfig
    from lfg.humans.presets import load_humans

    preset = load_humans(preset)
    return simulate_dataset(
        players,
        n_goals,
        games,
        seed + 1000 * players + n_goals,
        config=preset.game(GameConfig(n_humans=players, n_goals=n_goals)),
        humans=preset.assigned(),
    )


def _test_sets(players: int, games: int, seed: int, preset: Any = None):
    """Test games of `players` players: half with 1 goal, half with 2 (this mixture gives
    the paper's random-accuracy column: e.g. (1/3 + 1/4) / 2 = 0.29 for 3 players),
    played by the assigned-leader humans of `preset` (None: `default`)."""
    half = max(1, games // 2)
    return [_test_set(players, m, half, seed, preset) for m in (1, 2)]


def _scorers(model_path: str | None) -> dict[str, Any]:
    from lfg.graph.baselines import (
        directional_correlation_scores,
        heading_scores,
        nearest_scores,
    )
    from lfg.graph.mflica import mflica_scores

    sc: dict[str, Any] = {}
    if model_path is not None:
        from lfg.model.checkpoint import load_model

        sc["model"] = load_model(model_path).scores
    sc["heading"] = heading_scores
    sc["directional_correlation"] = directional_correlation_scores
    sc["mflica"] = mflica_scores
    # Follow whoever is closest: weak on goals, the strongest on real groups.
    sc["nearest"] = nearest_scores
    return sc


def _mean_factions(parts: list[dict[str, Any]]) -> dict[str, dict[str, float | None]]:
    """Per scorer, the mean over parts of root accuracy and initiator F-score."""

    def mean(vals: list[float | None]) -> float | None:
        got = [v for v in vals if v is not None]
        return float(np.mean(got)) if got else None

    names = list(parts[0].get("factions") or {})
    return {
        k: {
            m: mean([p["factions"][k][m] for p in parts])
            for m in ("root_accuracy", "initiator_f_score")
        }
        for k in names
    }


# Table I's rows: (model, row label, test players).
TABLE1_ROWS = (
    ("2p", "2 players, simulated", (3, 4, 5)),
    ("3p", "3 players, simulated", (4, 5)),
)


def table1_job(
    players: int,
    n_goals: int,
    games: int,
    seed: int,
    humans: dict[str, Any],
    models: list[str],
    stride: int,
) -> list[dict[str, Any]]:
    """One half of Table I's test set of `players` players (`_test_sets`: its games with
    `n_goals` goals; `seed` is the run's), scored by each model in `models` (paths) and
    every baseline.

    Returns per model the `evaluate_graph` fields Table I reports."""
    from lfg.experiments.evaluate import evaluate_graph
    from lfg.graph.mflica import mflica_factions
    from lfg.humans.presets import from_dict

    ds = _test_set(players, n_goals, games, seed, from_dict(humans))
    keep = ("accuracy", "random_accuracy", "baselines", "n_examples", "factions")
    out = []
    for path in models:
        r = evaluate_graph(
            ds, _scorers(path), stride=stride, faction_scorers={"mflica_factions": mflica_factions}
        )
        out.append({k: r[k] for k in keep})
    return out


def section_table1(run: Run) -> Jobs:
    """Table I: graph accuracy of the 2- and 3-player models on 3-5 simulated players."""
    s = run.cfg.sizes
    humans = run.cfg.preset.to_dict()
    half = max(1, s.table1_games // 2)  # `_test_sets`: half the games with 1 goal, half 2
    calls, index = [], {}
    players = [n for n in s.table1_players if any(n in ns for _, _, ns in TABLE1_ROWS)]
    if not players:
        raise LfgError("table1_players", f"must include one of 3, 4, 5, got {s.table1_players}")
    for n in players:
        names = [name for name, _, ns in TABLE1_ROWS if n in ns]
        paths = [run.model_path(name) for name in names]
        for m in (1, 2):
            index[(n, m)] = (len(calls), names)
            args = (n, m, half, run.cfg.seed, humans, paths, s.table1_stride)
            calls.append((table1_job, args))

    def finish(results: list[Any]) -> dict[str, Any]:
        rows = []
        for train_name, label, test_ns in TABLE1_ROWS:
            for n in (n for n in test_ns if n in players):
                parts = []
                for m in (1, 2):
                    i, names = index[(n, m)]
                    parts.append(results[i][names.index(train_name)])
                names = list(parts[0]["baselines"])
                rows.append(
                    {
                        "train": label,
                        "test": f"{n} players, simulated",
                        "accuracy": float(np.mean([p["accuracy"] for p in parts])),
                        "random_accuracy": float(np.mean([p["random_accuracy"] for p in parts])),
                        "baselines": {
                            k: float(np.mean([p["baselines"][k] for p in parts])) for k in names
                        },
                        "paper": paper.TABLE_I.get((label, f"{n} players, simulated")),
                        "n_examples": int(sum(p["n_examples"] for p in parts)),
                        "factions": _mean_factions(parts),
                    }
                )
        return {"rows": rows}

    return Jobs(calls, finish, costs=[3.0 * n for n in players for _ in (1, 2)])


def _eth_ucy_dir(run: Run) -> Path | None:
    """--eth-ucy, else $LFG_ETH_UCY, else the scenes shipped with lfg."""
    if run.cfg.eth_ucy is not None:
        return Path(run.cfg.eth_ucy)
    env = os.environ.get("LFG_ETH_UCY")
    if env:
        return Path(env)
    from lfg.data.scenes import scenes_dir

    return scenes_dir()


def real_scene_job(
    scene: str, window: float, max_games: int | None, model_path: str
) -> dict[str, Any]:
    """One ETH/UCY scene folder: group coherence and goal accuracy of the model and the
    baselines (`evaluate_real`, every 5th step)."""
    from lfg.data.eth_ucy import import_eth_ucy
    from lfg.data.scenes import scene_goals
    from lfg.experiments.evaluate import evaluate_real

    goals = scene_goals(Path(scene).name)
    ds = import_eth_ucy(Path(scene), window=window, goals=goals)
    if max_games:
        ds = ds.select(slice(0, max_games))
    r = evaluate_real(ds, _scorers(model_path), stride=5)
    return {
        "goals": goals,
        "group_coherence": r["group_coherence"],
        "goal_accuracy": {
            k: v for k, v in r["goal_accuracy"].items() if k in ("model", "chance", "baselines")
        },
    }


def section_real(run: Run) -> dict[str, Any] | Jobs:
    """Group coherence and goal inference on real pedestrians (no paper numbers)."""
    root = _eth_ucy_dir(run)
    if root is None or not root.is_dir():
        return {"skipped": "no ETH/UCY data found (pass --eth-ucy DIR)"}
    wanted = run.cfg.sizes.real_scenes
    scenes = [
        p
        for p in sorted(root.iterdir())
        if (p / "obsmat.txt").exists() and (wanted is None or p.name in wanted)
    ]
    s = run.cfg.sizes
    path = run.model_path("3p")
    calls = [(real_scene_job, (str(p), s.real_window, s.real_max_games, path)) for p in scenes]
    # A scene's cost grows with its recorded rows (people x frames).
    costs = [float((p / "obsmat.txt").stat().st_size) / 2e4 for p in scenes]

    def finish(results: list[Any]) -> dict[str, Any]:
        return {"scenes": {p.name: r for p, r in zip(scenes, results, strict=True)}}

    return Jobs(calls, finish, costs)


def section_transfer(run: Run) -> dict[str, Any]:
    """Leave-one-scene-out fine-tuning on the shipped ETH/UCY scenes (docs/evaluation.md)."""
    from lfg.experiments.transfer import TransferSettings, leave_one_scene_out, verdicts

    cfg = TransferSettings(window=run.cfg.sizes.real_window)
    scenes = run.cfg.sizes.real_scenes or None
    kw = {"scenes": scenes} if scenes else {}
    res = leave_one_scene_out(cfg, out_dir=run.out / "transfer", **kw)
    res["verdicts"] = verdicts(res)
    return res


def fig7_job(
    model_path: str,
    n_tasks: int,
    seed: int,
    steps: int,
    humans: dict,
    horizon: int,
    extra: tuple[str, ...] = (),
):
    """Fig. 7's edge task for LFG_edge, random and `extra` rows: name -> `EdgeResult`."""
    from lfg.experiments.edge import edge_policies, run_edge_task
    from lfg.humans.presets import from_dict
    from lfg.model.checkpoint import load_model

    model = load_model(model_path)
    pols = edge_policies(model, horizon, tuple(extra))
    return run_edge_task(
        model, pols, n_tasks=n_tasks, seed=seed, steps=steps, humans=from_dict(humans)
    )


def section_fig7(run: Run) -> Jobs:
    """Fig. 7: the robot becomes a human's leader (w_{i,r}) against a random robot."""
    from lfg.experiments.figures import plot_fig7

    s = run.cfg.sizes
    args = (
        run.model_path("3p"),
        s.fig7_tasks,
        run.cfg.seed,
        s.max_steps,
        run.cfg.preset.to_dict(),
        run.cfg.horizon,
        run.cfg.rows_for("edge"),
    )

    def finish(results: list[Any]) -> dict[str, Any]:
        (res,) = results
        plot_fig7(res, run.out / "fig7.png")
        return {
            k: {"mean": v.mean, "per_task": v.w_ir.mean(axis=1).tolist()} for k, v in res.items()
        }

    return Jobs([(fig7_job, args)], finish, costs=[2.0 * s.fig7_tasks * (1 + len(args[-1]))])


def _cells(s: Sizes, cfg: ReproduceConfig | None = None) -> list[tuple[str, str, int, int, int]]:
    """(table, kind, n, m, games) of every cell to play."""
    if cfg is not None and cfg.cells is not None:
        out = []
        for kind, n, m in parse_cells(cfg.cells):
            table = "IV" if kind == "cooperative" else ("II" if m == 2 else "III")
            games = s.cooperative_games if kind == "cooperative" else s.adversarial_games
            out.append((table, kind, n, m, cfg.games or games))
        return out
    if cfg is not None and cfg.games is not None:
        return [(t, k, n, m, cfg.games) for t, k, n, m, _ in _cells(s)]
    cells = []
    for n in s.table2_players:
        cells.append(("II", "adversarial", n, 2, s.adversarial_games))
    for m in s.table3_goals:
        if m != 2 or 4 not in s.table2_players:
            cells.append(("III", "adversarial", 4, m, s.adversarial_games))
    for m in s.table4_goals:
        cells.append(("IV", "cooperative", 4, m, s.cooperative_games))
    return cells


def section_tables(run: Run) -> Jobs:
    """Tables II-IV: every policy on the same games of every cell; Fig. 8."""
    runs, keys = [], []
    for table, kind, n, m, games in _cells(run.cfg.sizes, run.cfg):
        pols = paper.ADVERSARIAL_POLICIES if kind == "adversarial" else paper.COOPERATIVE_POLICIES
        pols = pols + run.cfg.rows_for(kind)
        seed = run.cfg.seed + 100 * n + m
        for pol in pols:
            runs.append((kind, n, m, games, seed, pol, None))
            keys.append((table, kind, n, m, pol))
    calls, costs, split = _cell_jobs(run, runs, run.cfg.preset.to_dict())
    return Jobs(calls, lambda results: _tables_result(run, keys, split(results)[0]), costs)


def cell_comparisons(raw: dict[str, dict], kind: str) -> dict[str, dict]:
    """Paired tests of one cell: every LFG row minus every baseline, and every extra row
    minus each of the paper's LFG rows ("A - B" -> `stats.paired_difference` or
    `paired_rate_difference`)."""
    from lfg.experiments.stats import paired_difference, paired_rate_difference

    metric, diff = (
        ("game_time", paired_difference)
        if kind == "adversarial"
        else ("success", paired_rate_difference)
    )
    pairs = [(a, b) for a in raw if a.startswith("LFG") for b in raw if not b.startswith("LFG")]
    pairs += [
        (a, b)
        for a in raw
        if a not in paper.LFG_ROWS and a.startswith("LFG")
        for b in paper.LFG_ROWS
        if b in raw
    ]
    return {
        f"{a} - {b}": diff(np.array(raw[a][metric]), np.array(raw[b][metric])) for a, b in pairs
    }


def _tables_result(run: Run, keys: list[tuple], results: list[dict]) -> dict[str, Any]:
    from lfg.experiments.figures import plot_fig8
    from lfg.experiments.stats import summarize, summarize_rate

    cells: dict[str, Any] = {}
    for (_table, kind, n, m, pol), r in zip(keys, results, strict=True):
        c = cells.setdefault(f"{kind}:{n}:{m}", {"kind": kind, "n": n, "m": m, "raw": {}})
        c["raw"][pol] = r
    for c in cells.values():
        raw = c["raw"]
        if c["kind"] == "adversarial":
            c["summary"] = {p: summarize(np.array(v["game_time"])) for p, v in raw.items()}
        else:
            c["summary"] = {p: summarize_rate(np.array(v["success"])) for p, v in raw.items()}
        c["paired"] = cell_comparisons(raw, c["kind"])
    plot_fig8(cells, run.out / "fig8.png", extra=run.cfg.extra_rows)
    return {"cells": cells, "extra_rows": list(run.cfg.extra_rows)}


ANIMATIONS = (
    ("adversarial", "fig9_adversarial.gif", 4, 2),
    ("cooperative", "fig10_cooperative.gif", 4, 3),
)


def section_animations(run: Run) -> Jobs:
    """Fig. 9 and Fig. 10 style GIFs: the LFG robot with the graph's edges as arrows."""
    humans = run.cfg.preset.to_dict()
    calls = [
        (
            animation_job,
            (
                run.model_path("3p"),
                kind,
                n,
                m,
                run.cfg.seed,
                str(run.out / name),
                run.cfg.horizon,
                run.cfg.sizes.max_steps,
                humans,
            ),
        )
        for kind, name, n, m in ANIMATIONS
    ]

    def finish(results: list[Any]) -> dict[str, Any]:
        return {"files": {kind: r for (kind, *_), r in zip(ANIMATIONS, results, strict=True)}}

    return Jobs(calls, finish, costs=[15.0] * len(calls))


def animation_job(
    model_path: str,
    kind: str,
    n: int,
    m: int,
    seed: int,
    path: str,
    horizon: int,
    max_steps: int,
    humans: dict[str, Any],
) -> str:
    """One animated game (`figures.animate_task`); returns the GIF's path."""
    from lfg.experiments.figures import animate_task
    from lfg.humans.presets import from_dict

    out = animate_task(
        model_path,
        kind,
        n,
        m,
        seed,
        Path(path),
        horizon=horizon,
        max_steps=max_steps,
        humans=from_dict(humans),
    )
    return str(out)


def _design(run: Run):
    from lfg.experiments.claims import Design

    s = run.cfg.sizes
    return Design(
        adversarial_games=s.claims_adversarial_games,
        cooperative_games=s.claims_cooperative_games,
        edge_tasks=s.claims_edge_tasks,
        adversarial_rows=run.cfg.rows_for("adversarial"),
        cooperative_rows=run.cfg.rows_for("cooperative"),
        edge_rows=run.cfg.rows_for("edge"),
    )


def _job_costs(jobs: list[tuple]) -> list[float]:
    """Rough costs of `tasks.group_runs` jobs, for the order a pool takes them in."""
    from lfg.planning.registry import policy_spec

    costs = []
    for _kind, n, _m, games, _seed, pols, *_ in jobs:
        planners = sum(policy_spec(p).needs_model for p, _ in pols)
        # Measured: a planner's game costs about 10x a baseline's; both pay a compile.
        costs.append(8.0 + 0.02 * games * n * planners if planners else 3.0 + 0.001 * games)
    return costs


# A sweep's edge task in this many jobs (of a share of its presets each): one per worker
# of this machine's two, so neither waits for the other's presets.
EDGE_SWEEP_JOBS = 2


def _edge_cost(args: tuple) -> float:
    """Rough cost of an edge job: (model, tasks, seed, steps, humans, k, extra rows)."""
    return 2.0 * max(1, int(args[1])) * (1 + len(args[6]))


def _cell_jobs(
    run: Run, runs: list[tuple], humans: dict[str, Any], extra: list[tuple] = ()
) -> tuple[list[tuple], list[float], Any]:
    """Single-policy runs (`tasks.group_runs`'s tuples) as cell jobs, with `extra`
    (fn, args) jobs beside them.

    Returns the calls, their rough costs, and `split`: the calls' results -> (the runs'
    results in order, the extra jobs' results)."""
    from lfg.experiments import tasks

    jobs, members = tasks.group_runs(
        runs, run.model_path("3p"), run.cfg.horizon, run.cfg.sizes.max_steps, humans
    )
    calls = [(tasks.run_cell_job, j) for j in jobs] + list(extra)
    costs = _job_costs(jobs) + [_edge_cost(args) for _, args in extra]

    def split(results: list[Any]) -> tuple[list[dict], list[Any]]:
        return tasks.ungroup(members, results[: len(jobs)]), results[len(jobs) :]

    return calls, costs, split


def _design_jobs(run: Run, design, humans: dict[str, Any]) -> tuple[list, list[float], Any]:
    """Every job of a claims design under one human model: (calls, costs, finish), where
    finish(results) -> the design's per-game results and verdicts."""
    from lfg.experiments.claims import collect, design_runs, run_edge_job, verdicts

    path = run.model_path("3p")
    runs, keys = design_runs(design)
    edge = (
        path,
        design.edge_tasks,
        design.seed,
        run.cfg.sizes.max_steps,
        humans,
        run.cfg.horizon,
        design.edge_rows,
    )
    calls, costs, split = _cell_jobs(run, runs, humans, [(run_edge_job, edge)])

    def finish(results: list[Any]) -> dict[str, Any]:
        played, (edge_result,) = split(results)
        out = collect(keys, played, edge_result)
        out["verdicts"] = verdicts(out)
        return out

    return calls, costs, finish


def _sweep_design_jobs(
    run: Run, design, sweep: list[dict[str, Any]]
) -> tuple[list, list[float], Any]:
    """The jobs of a claims design under each preset of a sweep (one structure of humans
    and game): each cell job plays every preset in one program (`tasks.run_sweep_job`), and
    `EDGE_SWEEP_JOBS` edge jobs play the edge task of a share of the presets each, one
    compile for all (`claims.run_edge_sweep_job`). finish(results) -> the design's
    results per preset."""
    from lfg.experiments import tasks
    from lfg.experiments.claims import collect, design_runs, run_edge_sweep_job, verdicts

    path = run.model_path("3p")
    runs, keys = design_runs(design)
    jobs, members = tasks.group_runs(runs, path, run.cfg.horizon, run.cfg.sizes.max_steps, None)
    n_edge = min(EDGE_SWEEP_JOBS, len(sweep))
    shares = [sweep[i::n_edge] for i in range(n_edge)]  # preset k in share k % n_edge
    edges = [
        (path, design.edge_tasks, design.seed, run.cfg.sizes.max_steps, share,
         run.cfg.horizon, design.edge_rows)
        for share in shares
    ]  # fmt: skip
    # The sweep replaces the jobs' one preset (their last argument).
    calls = [(tasks.run_sweep_job, (*j[:-1], sweep)) for j in jobs]
    calls += [(run_edge_sweep_job, e) for e in edges]
    # Rough: a sweep job compiles once and plays P presets' games.
    costs = [c * (0.5 + 0.5 * len(sweep)) for c in _job_costs(jobs)]
    costs += [_edge_cost(e) * (0.5 + 0.5 * len(e[4])) for e in edges]

    def finish(results: list[Any]) -> list[dict[str, Any]]:
        played, edge_shares = results[: len(jobs)], results[len(jobs) :]
        edge_results = [edge_shares[k % n_edge][k // n_edge] for k in range(len(sweep))]
        out = []
        for k, edge_k in enumerate(edge_results):
            point = collect(keys, tasks.ungroup(members, [r[k] for r in played]), edge_k)
            point["verdicts"] = verdicts(point)
            out.append(point)
        return out

    return calls, costs, finish


def _presets_design_jobs(
    run: Run, design, presets: list[dict[str, Any]]
) -> tuple[list, list[float], Any]:
    """The jobs of a claims design under each of `presets`: the presets whose humans and
    games share a structure (only numbers differ, the body radius among them unless it
    is 0) play as one sweep, each cell's policies compiled once for all of them
    (`_sweep_design_jobs`); a preset of its own structure alone. finish(results) -> the
    design's results per preset, in order."""
    from lfg.game.config import GameConfig
    from lfg.game.params import structure
    from lfg.humans.presets import from_dict

    game = GameConfig()
    groups: dict[Any, list[int]] = {}  # one program's presets, by structure
    for i, h in enumerate(presets):
        p = from_dict(h)
        groups.setdefault((structure(p.humans), structure(p.game(game))), []).append(i)
    order = [i for idx in groups.values() for i in idx]
    parts = []
    for idx in groups.values():
        if len(idx) == 1:
            calls, costs, fin = _design_jobs(run, design, presets[idx[0]])
            parts.append((calls, costs, lambda r, fin=fin: [fin(r)]))
        else:
            parts.append(_sweep_design_jobs(run, design, [presets[i] for i in idx]))
    joined = _joined(parts, lambda per_group: [r for rs in per_group for r in rs])

    def finish(results: list[Any]) -> list[dict[str, Any]]:
        by_preset = dict(zip(order, joined.finish(results), strict=True))
        return [by_preset[i] for i in range(len(presets))]

    return joined.calls, joined.costs, finish


def _joined(parts: list[tuple[list, list[float], Any]], combine) -> Jobs:
    """One `Jobs` of several (calls, costs, finish) parts: combine(list of part results)."""
    calls, costs, bounds = [], [], []
    for c, k, _ in parts:
        bounds.append((len(calls), len(calls) + len(c)))
        calls += c
        costs += k

    def finish(results: list[Any]) -> dict[str, Any]:
        return combine([f(results[a:b]) for (a, b), (_, _, f) in zip(bounds, parts, strict=True)])

    return Jobs(calls, finish, costs)


def section_claims(run: Run) -> Jobs:
    """Each claim of the paper about the robot, under each human-model preset; presets of
    one structure play as one sweep (`_presets_design_jobs`)."""
    from dataclasses import asdict

    from lfg.humans.presets import load_humans

    design = _design(run)
    names = list(run.cfg.sizes.claims_presets)
    if run.cfg.humans not in names:
        names.insert(0, run.cfg.humans)
    own = run.will_have("fig7") and _tables_kinds(run) == {"adversarial", "cooperative"}
    played = [n for n in names if not (own and n == run.cfg.humans)]
    calls, costs, finish = _presets_design_jobs(
        run, design, [load_humans(n).to_dict() for n in played]
    )

    def combine(results: list[Any]) -> dict[str, Any]:
        presets, sources = {}, {}
        got = dict(zip(played, finish(results), strict=True))
        for name in names:
            if name in got:
                presets[name], sources[name] = got[name], "design"
            else:
                presets[name], sources[name] = _claims_from_tables(run), "tables"
        return {"design": asdict(design), "presets": presets, "sources": sources}

    return Jobs(calls, combine, costs)


def _tables_kinds(run: Run) -> set[str]:
    """The task kinds of the tables' cells this run has or will have."""
    if "tables" in run.results:
        return {c["kind"] for c in run.results["tables"]["cells"].values()}
    if "tables" in run.planned:
        return {kind for _, kind, *_ in _cells(run.cfg.sizes, run.cfg)}
    return set()


def _claims_from_tables(run: Run) -> dict[str, Any]:
    """The run's own human model needs no extra games: its claims are checked on the tables'
    cells (full sizes, their seeds) and Fig. 7's tasks (both sections finished)."""
    from lfg.experiments.claims import verdicts

    tables, fig7 = run.results["tables"], run.results["fig7"]
    out = {
        "cells": {
            k: {f: c[f] for f in ("kind", "n", "m", "raw")} for k, c in tables["cells"].items()
        },
        "edge": {k: v["per_task"] for k, v in fig7.items() if isinstance(v, dict)},
    }
    out["verdicts"] = verdicts(out)
    return out


def section_sensitivity(run: Run) -> Jobs:
    """The claims design along a sweep of each chosen or fitted human setting.

    The points that share the default's structure (only a number differs, the body
    radius too) are played as one sweep (`_presets_design_jobs`); a point of another
    structure (body radius 0: bodies off) on its own."""
    from dataclasses import asdict

    from lfg.experiments.claims import SWEEPS, get_setting, with_setting
    from lfg.experiments.figures import plot_sensitivity

    design = _design(run)
    base = run.cfg.preset.to_dict()
    # Point 0 is the default; a sweep point at the default reuses it.
    presets = [base]
    points: list[tuple[str, Any, float, int]] = []  # (sweep, its default, value, preset)
    wanted = run.cfg.sizes.sweeps
    for sw in SWEEPS:
        if wanted is not None and sw.name not in wanted:
            continue
        default = get_setting(base, sw.name)
        for v in sw.values:
            if default is not None and np.isclose(v, default):
                points.append((sw.name, default, v, 0))
            else:
                points.append((sw.name, default, v, len(presets)))
                presets.append(with_setting(base, sw.name, v))
    calls, costs, per_preset = _presets_design_jobs(run, design, presets)

    def combine(results_in: list[Any]) -> dict[str, Any]:
        results = per_preset(results_in)
        sweeps: dict[str, dict[str, Any]] = {}
        for name, default, v, i in points:
            sw = sweeps.setdefault(name, {"name": name, "default": default, "points": []})
            sw["points"].append({"value": v, "default": i == 0, **results[i]})
        out = {"design": asdict(design), "sweeps": list(sweeps.values())}
        plot_sensitivity(out, run.out / "sensitivity.png")
        return out

    return Jobs(calls, combine, costs)


# What the LFG policies add to the paper's planner, switched off one at a time.
ABLATIONS = {
    "LFG_closest_pursuer": {"": {}, "flat off": {"flat": 0.0}},
    "LFG_influential_pursuer": {
        "": {},
        "flat off": {"flat": 0.0},
        "no followers: closest": {"no_followers": "closest"},
    },
}


def _tables_games(run: Run) -> dict[str, int]:
    """ "kind:n:m" -> games of each cell the tables section has or will have."""
    if "tables" in run.results:
        cells = run.results["tables"]["cells"]
        return {k: int(c["summary"]["random"]["n"]) for k, c in cells.items()}
    if "tables" in run.planned:
        return {f"{k}:{n}:{m}": g for _, k, n, m, g in _cells(run.cfg.sizes, run.cfg)}
    return {}


def section_ablations(run: Run) -> Jobs:
    """The pursuit fallback (`flat`) and the no-follower rule of i*, on and off."""
    design = _design(run)
    humans = run.cfg.preset.to_dict()
    cells = [
        ("adversarial", 4, 2, design.adversarial_games),
        ("cooperative", 4, 3, design.cooperative_games),
    ]
    # The full policies and random are the tables' rows when those cells were played (the
    # tables' seeds and sizes); otherwise the design's.
    tables = _tables_games(run)
    reuse = all(f"{k}:{n}:{m}" in tables for k, n, m, _ in cells)
    if reuse:
        cells = [(k, n, m, tables[f"{k}:{n}:{m}"]) for k, n, m, _ in cells]
    runs, keys = [], []
    for kind, n, m, games in cells:
        seed = (run.cfg.seed + 100 * n + m) if reuse else design.seed + 100 * n + m
        for pol, variants in ABLATIONS.items():
            for label, planner in variants.items():
                if reuse and not label:
                    continue
                runs.append((kind, n, m, games, seed, pol, planner or None))
                keys.append((kind, n, m, pol, label))
        for base in () if reuse else ("random",):
            runs.append((kind, n, m, games, seed, base, None))
            keys.append((kind, n, m, base, ""))
    calls, costs, split = _cell_jobs(run, runs, humans)

    def finish(results: list[Any]) -> dict[str, Any]:
        reused = {}
        if reuse:
            for kind, n, m, _ in cells:
                raw = run.results["tables"]["cells"][f"{kind}:{n}:{m}"]["raw"]
                for pol in (*ABLATIONS, "random"):
                    reused[(kind, n, m, pol, "")] = raw[pol]
        pairs = list(zip(keys, split(results)[0], strict=True)) + list(reused.items())
        return _ablations_result(pairs, reuse)

    return Jobs(calls, finish, costs)


def _ablations_result(pairs: list[tuple[tuple, dict]], reuse: bool) -> dict[str, Any]:
    from lfg.experiments.stats import paired_difference, paired_rate_difference

    out: dict[str, Any] = {}
    for (kind, n, m, pol, label), r in pairs:
        c = out.setdefault(f"{kind}:{n}:{m}", {"kind": kind, "n": n, "m": m, "rows": {}})
        c["rows"][f"{pol} ({label})" if label else pol] = r
    for c in out.values():
        metric = "game_time" if c["kind"] == "adversarial" else "success"
        diff = paired_difference if c["kind"] == "adversarial" else paired_rate_difference
        rows = c["rows"]
        c["summary"] = {k: float(np.mean(v[metric])) for k, v in rows.items()}
        c["vs_full"] = {}
        for pol, variants in ABLATIONS.items():
            for label in variants:
                if label:
                    a, b = rows[f"{pol} ({label})"][metric], rows[pol][metric]
                    c["vs_full"][f"{pol} ({label})"] = diff(np.array(a), np.array(b))
    return {"cells": out, "source": "tables" if reuse else "design"}


SECTION_FNS = {
    "training": section_training,
    "table1": section_table1,
    "real": section_real,
    "fig7": section_fig7,
    "tables": section_tables,
    "ablations": section_ablations,
    "claims": section_claims,
    "sensitivity": section_sensitivity,
    "transfer": section_transfer,
    "animations": section_animations,
}


def _run_sections(run: Run, only: tuple[str, ...], results: dict[str, Any]) -> None:
    """Read back the cached sections; run the others: each section function either
    returns its result or queues `Jobs`, and then the queue runs (`_run_queue`)."""
    queued: list[tuple[str, Jobs]] = []
    for name in SECTIONS:
        saved = run.saved(name)
        if name in only and saved is None:
            print(f"[{name}] running ...", flush=True)
            t1 = time.perf_counter()
            out = SECTION_FNS[name](run)
            if isinstance(out, Jobs):
                queued.append((name, out))
                run.planned.add(name)
            else:
                results[name] = run.store(name, out, time.perf_counter() - t1)
        elif saved is not None:
            if name in only:
                print(f"[{name}] cached ({run.sections_dir / name}.json)")
            results[name] = saved
        if name in results:
            run.results[name] = results[name]
    _run_queue(run, queued, results)


def _run_queue(run: Run, queued: list[tuple[str, Jobs]], results: dict[str, Any]) -> None:
    """Every queued section's jobs on the backend at once, costliest first (so that both
    workers stay busy until the end); then each section finishes, in order, once its own
    jobs are done (a section may read the ones before it)."""
    from tqdm.auto import tqdm

    order = [
        (qi, ci, (jobs.costs or [1.0] * len(jobs.calls))[ci])
        for qi, (_, jobs) in enumerate(queued)
        for ci in range(len(jobs.calls))
    ]
    order.sort(key=lambda o: -o[2])
    t0 = time.perf_counter()
    bar = tqdm(total=len(order), desc="reproduce", unit="job", leave=False)
    handles = {}
    for qi, ci, _ in order:
        fn, args = queued[qi][1].calls[ci]
        h = run.backend.submit(_timed, fn, args)
        if hasattr(h, "add_done_callback"):  # a worker's future
            h.add_done_callback(lambda _f: bar.update(1))
        handles[(qi, ci)] = h
    try:
        for qi, (name, jobs) in enumerate(queued):
            outs = []
            for ci in range(len(jobs.calls)):
                h = handles[(qi, ci)]
                outs.append(h.result())
                if not hasattr(h, "add_done_callback"):
                    bar.update(1)
            result = jobs.finish([o[0] for o in outs])
            wall = time.perf_counter() - t0
            results[name] = run.store(
                name, result, wall, [o[1] for o in outs], [o[2] for o in outs]
            )
            run.results[name] = results[name]
            run.planned.discard(name)
    finally:
        bar.close()


def reproduce(cfg: ReproduceConfig, only: tuple[str, ...] = DEFAULT_SECTIONS) -> dict[str, Any]:
    """Run (or resume) the reproduction; write the report; return every number.

    The report also shows every other section already cached in `cfg.out` for the same
    settings (so `--only sensitivity` after a full run adds the sweep to the same report).
    """
    unknown = set(only) - set(SECTIONS)
    if unknown:
        raise LfgError("sections", f"unknown {sorted(unknown)}; allowed {list(SECTIONS)}")
    if cfg.recipe not in ("cpu", "paper", "paper-tbptt"):
        raise LfgError("recipe", f"unknown recipe {cfg.recipe!r}; allowed cpu, paper, paper-tbptt")
    from lfg.experiments.compile_cache import backend_opt_level, compile_cache, default_cache_dir

    cache = cfg.compile_cache
    t0 = time.perf_counter()
    results: dict[str, Any] = {"config": cfg.fingerprint()}
    # The cache is set before any compile and before the workers spawn.
    with (
        backend_opt_level(cfg.xla_opt_level),
        compile_cache(default_cache_dir() if cache == "default" else cache),
    ):
        run = Run(cfg)
        try:
            _run_sections(run, only, results)
        finally:
            run.close()
    results["wall_s"] = round(time.perf_counter() - t0, 1)
    from lfg.experiments.claims import refresh_verdicts
    from lfg.experiments.write_report import build_report

    refresh_verdicts(results)

    build_report(results, cfg).write(run.out, results)
    return results
