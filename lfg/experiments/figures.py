"""The reproduction's figures: Fig. 5, 7, 8 as PNGs, Fig. 9-10 as GIFs with graph arrows."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lfg.experiments import paper  # noqa: E402
from lfg.fileio import atomic_output  # noqa: E402


def _save(fig, path: Path) -> Path:
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_fig5(models: dict[str, Any], path: Path) -> Path:
    """Validation accuracy against training steps (paper Fig. 5)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for name, m in models.items():
        h = m["history"]
        if h:
            ax.plot(
                [x["step"] for x in h],
                [x["val_acc"] for x in h],
                marker="o",
                ms=3,
                label=f"{name[0]} players, simulated (ours)",
            )
    for label, acc in (("2 players, simulated", 0.83), ("3 players, simulated", 0.74)):
        ax.axhline(acc, ls="--", lw=1, color="grey")
        ax.text(ax.get_xlim()[1], acc, f" paper {label}: {acc}", va="center", fontsize=7)
    ax.set_xlabel("training step")
    ax.set_ylabel("validation accuracy")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_fig7(res: dict[str, Any], path: Path) -> Path:
    """Smoothed w_{i,r} over time, mean over tasks (paper Fig. 7)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    colors = {"LFG": "tab:orange", "random": "grey", "LFG_plan_edge": "tab:blue"}
    for name, r in res.items():
        curve = r.smoothed.mean(axis=0)
        c = colors.get(name)
        ax.plot(curve, color=c, label=f"{name} (mean {r.mean:.2f})")
        ax.axhline(r.mean, color=c, ls="--", lw=1)
    for name, v in paper.FIG7.items():
        ax.axhline(v, color=colors.get(name), ls=":", lw=1)
    ax.set_xlabel("timestep")
    ax.set_ylabel("w_{i,r} (smoothed)")
    ax.set_ylim(0, 1)
    ax.set_title("dotted: the paper's means (0.73, 0.26)", fontsize=8)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_fig8(cells: dict[str, Any], path: Path, extra: tuple[str, ...] = ()) -> Path:
    """Mean game time against the number of players, adversarial m = 2 (paper Fig. 8), with
    the `extra` rows of ours that were played (no paper line)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    adv = sorted(
        (c for c in cells.values() if c["kind"] == "adversarial" and c["m"] == 2),
        key=lambda c: c["n"],
    )
    for i, pol in enumerate((*paper.ADVERSARIAL_POLICIES, *extra)):
        ns = [c["n"] for c in adv if pol in c["summary"]]
        if not ns:
            continue
        mean = [c["summary"][pol]["mean"] for c in adv if pol in c["summary"]]
        lo = [c["summary"][pol]["ci95_low"] for c in adv if pol in c["summary"]]
        hi = [c["summary"][pol]["ci95_high"] for c in adv if pol in c["summary"]]
        color = f"C{i}"
        ax.errorbar(
            ns,
            mean,
            yerr=[np.subtract(mean, lo), np.subtract(hi, mean)],
            marker="o",
            capsize=3,
            color=color,
            label=pol if pol in paper.TABLE_II else f"{pol} (ours)",
            ls="--" if pol not in paper.TABLE_II else "-",
        )
        if pol not in paper.TABLE_II:
            continue
        pn = sorted(paper.TABLE_II[pol])
        ax.plot(pn, [paper.TABLE_II[pol][n][0] for n in pn], ls=":", color=color)
    ax.set_xlabel("number of players n (m = 2 goals)")
    ax.set_ylabel("game time (steps)")
    ax.set_title("solid: ours (95% CI); dotted: the paper; dashed: rows not in it", fontsize=8)
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_sensitivity(r: dict[str, Any], path: Path) -> Path:
    """Each policy's result (rows: adversarial time, cooperative success, edge w_ir) against
    each swept human setting (columns)."""
    sweeps = r["sweeps"]
    fig, axes = plt.subplots(3, len(sweeps), figsize=(2.6 * len(sweeps), 7), squeeze=False)
    for col, sw in enumerate(sweeps):
        xs = [pt["value"] for pt in sw["points"]]
        series: dict[tuple[int, str], list[float]] = {}
        for pt in sw["points"]:
            for c in pt["cells"].values():
                row = 0 if c["kind"] == "adversarial" else 1
                key = "game_time" if row == 0 else "success"
                for pol, v in c["raw"].items():
                    series.setdefault((row, pol), []).append(float(np.mean(v[key])))
            for pol, w in pt["edge"].items():
                series.setdefault((2, pol), []).append(float(np.mean(w)))
        for (row, pol), ys in series.items():
            n_cells = len(ys) // len(xs)
            ys = np.asarray(ys).reshape(len(xs), n_cells).mean(axis=1)
            axes[row, col].plot(xs, ys, marker="o", label=pol)
        for row in range(3):
            ax = axes[row, col]
            if sw["default"] is not None:
                ax.axvline(sw["default"], color="grey", ls=":", lw=1)
            ax.tick_params(labelsize=7)
        axes[2, col].set_xlabel(sw["name"], fontsize=8)
    for row, label in enumerate(("adversarial game time", "cooperative success", "edge w_{i,r}")):
        axes[row, 0].set_ylabel(label, fontsize=8)
    handles, labels = [], []
    for row in range(3):
        h, lab = axes[row, 0].get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="upper center", ncol=4, fontsize=7)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return _save(fig, path)


def animate_task(
    model_path: str,
    kind: str,
    n: int,
    m: int,
    seed: int,
    path: Path,
    horizon: int = 20,
    max_steps: int = 1000,
    humans: Any = None,
) -> Path:
    """One game of the LFG_influential_pursuer robot, drawn with the graph's edges."""
    from lfg.data.simulate import trajectory_to_dataset
    from lfg.experiments.tasks import CellSpec, run_cell
    from lfg.graph import prune_greedy_jit
    from lfg.model.checkpoint import load_model
    from lfg.planning.registry import make_policy
    from lfg.render import render_game

    model = load_model(model_path)
    cell = CellSpec(kind, n, m, 1, seed, max_steps)
    pol = make_policy("LFG_influential_pursuer", kind, model, horizon=horizon)
    out = run_cell(cell, {"lfg": pol}, humans=humans, keep_trajectories=True)["lfg"]
    tr = out.trajectory
    ds = trajectory_to_dataset(tr, tr.final.goal_pos, cell.config(), np.arange(1), {})
    w = model.scores(ds)[0]  # (T, A, A + M)
    leader = np.asarray(prune_greedy_jit(w))

    def edges(t: int):
        return [(i, int(leader[t, i]), float(w[t, i, leader[t, i]])) for i in range(ds.n_agents)]

    return render_game(ds, 0, path, edges_fn=edges)
