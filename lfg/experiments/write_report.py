"""Turn the reproduction's numbers into a report beside the paper's, with verdicts."""

from __future__ import annotations

from typing import Any

import numpy as np

from lfg.experiments import paper
from lfg.experiments.report import Report


def _f(x: Any, nd: int = 2) -> str:
    return "—" if x is None else f"{x:.{nd}f}"


def _training(rep: Report, r: dict[str, Any]) -> None:
    rep.heading("Pairwise model: validation accuracy (Sec. III-A, Fig. 5)")
    rows = []
    for name, label in (("2p", "2 players, simulated"), ("3p", "3 players, simulated")):
        m = r["models"][name]
        rows.append(
            [
                label,
                _f(m["val_acc"]),
                _f(paper.VAL_ACCURACY[label]),
                m["steps"],
                _f(m["train_wall_s"], 0),
            ]
        )
    rep.table(["training data", "ours", "paper", "steps", "training wall time (s)"], rows)
    ok = all(
        (r["models"][n]["val_acc"] or 0) >= paper.VAL_ACCURACY[lab]
        for n, lab in (("2p", "2 players, simulated"), ("3p", "3 players, simulated"))
    )
    rep.text(
        "Verdict: "
        + (
            "both models reach or beat the paper's validation accuracy."
            if ok
            else "below the paper's validation accuracy (see the table)."
        )
    )
    rep.image("fig5.png", "Fig. 5: validation accuracy against training steps")


def _table1(rep: Report, r: dict[str, Any]) -> None:
    rep.heading("Table I: leader-follower graph accuracy")
    rows, wins, beats = [], 0, 0
    for row in r["rows"]:
        p = row["paper"] or (None, None)
        base = row["baselines"]
        best_base = max(base.values()) if base else 0.0
        wins += row["accuracy"] >= (p[0] or 0)
        beats += row["accuracy"] > best_base
        rows.append(
            [
                row["train"],
                row["test"],
                _f(row["accuracy"]),
                _f(p[0]),
                _f(row["random_accuracy"]),
                _f(p[1]),
            ]
            + [_f(v) for v in base.values()]
        )
    names = list(r["rows"][0]["baselines"]) if r["rows"] else []
    rep.table(
        [
            "training",
            "testing",
            "LFG (ours)",
            "LFG (paper)",
            "random (ours)",
            "random (paper)",
            *names,
        ],
        rows,
    )
    n = len(r["rows"])
    rep.text(
        f"Verdict: ours at or above the paper's LFG accuracy in {wins} of {n} rows; "
        f"above every baseline in {beats} of {n} rows. Test games: half with 1 goal, "
        "half with 2 (this mixture reproduces the paper's random column); accuracy is "
        "the mean over leader configurations of the fraction of agents whose G* "
        "leader is the true one (docs/evaluation.md)."
    )
    _factions_table(rep, r["rows"])


def _factions_table(rep: Report, rows: list[dict[str, Any]]) -> None:
    """Root accuracy and initiator F-score per scorer, for rows with a "factions" entry
    (name -> `FactionAccuracy.to_dict`, as in `evaluate_graph`'s "factions")."""
    rows = [row for row in rows if row.get("factions")]
    if not rows:
        return
    names = list(rows[0]["factions"])
    out = []
    for row in rows:
        fac = row["factions"]
        cells = [
            f"{_f(fac[k]['root_accuracy'])} / {_f(fac[k]['initiator_f_score'])}"
            if k in fac
            else "—"
            for k in names
        ]
        out.append([row["train"], row["test"], *cells])
    rep.text(
        "Factions (lfg.graph.factions, example means): accuracy of each agent's root (the "
        "agent at the top of its chain) / F-score of the initiators (agents following a "
        "goal), from G*; mflica_factions: mFLICA's own factions."
    )
    rep.table(["training", "testing", *names], out)


def _real(rep: Report, r: dict[str, Any]) -> None:
    rep.heading("Real pedestrians (ETH/UCY; no paper numbers)")
    if "skipped" in r:
        rep.text(f"Skipped: {r['skipped']}")
        return
    rows = []
    for scene, s in r["scenes"].items():
        gc, ga = s["group_coherence"], s["goal_accuracy"]
        rows.append(
            [
                scene,
                _f(gc["model"]),
                _f(gc["chance"]),
                " / ".join(f"{k} {_f(v)}" for k, v in gc["baselines"].items()),
                _f(ga["model"]),
                _f(ga["chance"]),
                " / ".join(f"{k} {_f(v)}" for k, v in ga["baselines"].items()),
            ]
        )
    rep.table(
        [
            "scene",
            "group coherence: model",
            "chance",
            "baselines",
            "goal accuracy: model",
            "chance",
            "baselines",
        ],
        rows,
    )


def _transfer(rep: Report, r: dict[str, Any]) -> None:
    from lfg.experiments.transfer import markdown_rows

    rep.heading("Transfer to real people: leave-one-scene-out fine-tuning (no paper numbers)")
    rep.text(
        "Each scene is scored by the 3p model fine-tuned on the other scenes with hindsight "
        "labels (real), by the untuned 3p model (base) and by the baselines: goal accuracy "
        "/ group coherence (docs/evaluation.md, lfg.experiments.transfer)."
    )
    head, rows = markdown_rows(r)
    rep.table(head, rows)
    lines = []
    for scene, v in r.get("verdicts", {}).items():
        goal = "at or above" if v["goal_at_least_best_baseline"] else "below"
        coh = "above" if v["coherence_above_every_baseline"] else "not above"
        lines.append(
            f"{scene}: goal accuracy {goal} the best baseline ({v['best_goal_baseline']}); "
            f"group coherence {coh} every baseline (best: {v['best_coherence_baseline']})."
        )
    if lines:
        rep.text(" ".join(lines))


def _fig7(rep: Report, r: dict[str, Any]) -> None:
    rep.heading("Fig. 7: changing an edge (the robot becomes a human's leader)")
    rep.table(
        ["robot", "mean w_{i,r} (ours)", "paper"],
        [[k, _f(v["mean"]), _f(paper.FIG7.get(k))] for k, v in r.items() if isinstance(v, dict)],
    )
    lfg, rnd = r["LFG"]["mean"], r["random"]["mean"]
    rep.text(
        f"Verdict: the LFG robot {'raises' if lfg > rnd else 'does not raise'} w_{{i,r}} "
        f"above the random robot ({lfg:.2f} vs {rnd:.2f}; paper 0.73 vs 0.26)."
    )
    robots = {k: np.array(v["per_task"]) for k, v in r.items() if isinstance(v, dict)}
    ours = [k for k in robots if k not in ("LFG", "random")]
    if ours:
        from lfg.experiments.stats import paired_difference

        parts = []
        for a in ours:
            for b in (x for x in robots if x != a):
                d = paired_difference(robots[a], robots[b])
                parts.append(f"{a} - {b} {d['mean']:+.2f} (p = {d['p_ttest']:.3f})")
        rep.text(
            "Our rows (not the paper's; LFG is LFG_edge), per-task mean w_{i,r} paired over "
            f"the {len(robots['LFG'])} tasks: " + "; ".join(parts) + "."
        )
    rep.image("fig7.png", "Fig. 7: smoothed w_{i,r} over time, mean over tasks")


def _cell_text(c: dict[str, Any], pol: str) -> str:
    s = c["summary"].get(pol)
    if s is None:
        return "—"
    if c["kind"] == "adversarial":
        return f"{s['mean']:.1f} ± {s['std']:.1f}"
    return f"{s['rate']:.2f} [{s['ci95_low']:.2f}, {s['ci95_high']:.2f}]"


def _tables(rep: Report, r: dict[str, Any]) -> None:
    cells = r["cells"]
    specs = (
        (
            "Table II: adversarial game time, m = 2 (mean ± sd)",
            "adversarial",
            "n",
            lambda c: c["m"] == 2,
            paper.TABLE_II,
            paper.ADVERSARIAL_POLICIES,
        ),
        (
            "Table III: adversarial game time, n = 4 (mean ± sd)",
            "adversarial",
            "m",
            lambda c: c["n"] == 4,
            paper.TABLE_III,
            paper.ADVERSARIAL_POLICIES,
        ),
        (
            "Table IV: cooperative success rate, n = 4 [95% CI]",
            "cooperative",
            "m",
            lambda c: True,
            paper.TABLE_IV,
            paper.COOPERATIVE_POLICIES,
        ),
    )
    for title, kind, axis, keep, ref, paper_pols in specs:
        rep.heading(title)
        cs = sorted(
            (c for c in cells.values() if c["kind"] == kind and keep(c)), key=lambda c: c[axis]
        )
        if not cs:
            rep.text("Not run at these sizes.")
            continue
        # The paper's rows, then ours (every other row the run played), in the run's order.
        played = dict.fromkeys(p for c in cs for p in c["summary"])
        pols = [*paper_pols, *(p for p in played if p not in paper_pols)]
        header = (
            ["policy"]
            + [f"{axis}={c[axis]} ours" for c in cs]
            + [f"{axis}={c[axis]} paper" for c in cs]
        )
        rows = []
        for pol in pols:
            theirs = ref.get(pol, {})
            paper_cells = []
            for c in cs:
                v = theirs.get(c[axis])
                paper_cells.append(
                    "—"
                    if v is None
                    else (f"{v[0]:.1f} ± {v[1]:.1f}" if isinstance(v, tuple) else f"{v:.2f}")
                )
            rows.append([pol] + [_cell_text(c, pol) for c in cs] + paper_cells)
        rep.table(header, rows)
        rep.text("Verdict: " + _verdict(cs, kind, axis) + " " + _vs_paper(cs, kind, axis, ref))
        ours = [p for p in pols if p not in paper_pols and p.startswith("LFG")]
        if ours:
            rep.text(_extra_verdict(cs, ours, axis))
    rep.image("fig8.png", "Fig. 8: adversarial game time against the number of players")


def _vs_paper(cs: list[dict[str, Any]], kind: str, axis: str, ref: dict) -> str:
    """How far our LFG numbers are from the paper's, averaged over the table's cells."""
    key = "mean" if kind == "adversarial" else "rate"
    parts = []
    for pol in paper.LFG_ROWS:
        diffs = []
        for c in cs:
            v = ref.get(pol, {}).get(c[axis])
            if v is not None and pol in c["summary"]:
                theirs = v[0] if isinstance(v, tuple) else v
                diffs.append((c["summary"][pol][key] - theirs, theirs))
        if diffs:
            d = float(np.mean([x for x, _ in diffs]))
            rel = float(np.mean([x / t for x, t in diffs if t]))
            amount = f"{d:+.1f} steps" if kind == "adversarial" else f"{d:+.2f} success rate"
            parts.append(f"{pol} differs from the paper by {amount} ({rel:+.0%}) on average")
    return ("Against the paper: " + "; ".join(parts) + ".") if parts else ""


def _extra_verdict(cs: list[dict[str, Any]], ours: list[str], axis: str) -> str:
    """Each of our rows against the baselines and the paper's LFG rows, cell by cell."""
    parts = []
    for pol in ours:
        cells = []
        for c in cs:
            tests = {
                k.split(" - ")[1]: d for k, d in c["paired"].items() if k.startswith(pol + " ")
            }
            if not tests:
                continue
            won = [b for b, d in tests.items() if d["mean"] > 0 and d["significant"]]
            worst_b, worst = min(tests.items(), key=lambda kv: kv[1]["mean"])
            cells.append(
                f"{axis}={c[axis]}: beats {len(won)} of {len(tests)} rivals"
                f" (worst {worst_b} {worst['mean']:+.2f})"
            )
        parts.append(f"{pol} (ours, not the paper's): " + "; ".join(cells))
    return (
        "Our rows, paired on the same games against every baseline and the paper's LFG rows "
        "(p < 0.05): " + ". ".join(parts) + "."
    )


def _verdict(cs: list[dict[str, Any]], kind: str, axis: str) -> str:
    lines = []
    total = sig = 0
    for c in cs:
        for pair, d in c["paired"].items():
            if pair.split(" - ")[1].startswith("LFG"):
                continue  # ours against the paper's rows: reported by `_extra_verdict`
            total += 1
            sig += d["mean"] > 0 and d["significant"]
        key = "mean" if kind == "adversarial" else "rate"
        best = max(c["summary"], key=lambda p: c["summary"][p][key])
        lines.append(f"{axis}={c[axis]}: best {best}")
    metric = "longer games" if kind == "adversarial" else "higher success"
    return (
        f"an LFG policy beats a baseline ({metric}, paired on the same games, p < 0.05) "
        f"in {sig} of {total} LFG-vs-baseline comparisons; " + "; ".join(lines) + "."
    )


def _claim_cell(v: dict[str, Any], claim: str) -> str:
    """One verdict of the claims table, with the test it rests on."""
    mark = "holds" if v["holds"] else "fails"
    if claim == "adversarial":
        parts = [
            f"{c['cell']}: {c['policy'].removeprefix('LFG_')} worst margin {c['worst_margin']:+.0f}"
            f" steps, p <= {c['worst_p']:.3f}"
            for c in v["cells"]
        ]
        return f"{mark} ({v['cells_holding']}/{len(v['cells'])} cells; " + "; ".join(parts) + ")"
    if claim == "cooperative":
        parts = [f"m={c['m']}: {c['difference']:+.2f} (p={c['p']:.2f})" for c in v["cells"]]
        comp = "competitive" if v["competitive"] else "significantly worse somewhere"
        adv = "significant" if v.get("advantage_at_max_m") else "no significant"
        return (
            f"{mark} ({comp}; {adv} advantage at the largest m; slope "
            f"{v['slope_per_goal']:+.3f}/goal; " + "; ".join(parts) + ")"
        )
    if claim == "planner":
        if not v.get("played"):
            return "not played (no extra rows)"
        parts = [
            f"{c['cell']}: {c['policy'].removeprefix('LFG_')} worst {c['worst_margin']:+.2f} "
            f"vs {c['worst_rival']}, p <= {c['worst_p']:.3f}"
            for c in v["cells"]
        ]
        return (
            f"{mark} ({v['cells_holding']}/{len(v['cells'])} cells beat every rival, "
            f"{v.get('cells_beating_baselines', 0)}/{len(v['cells'])} every paper baseline; "
            + "; ".join(parts)
            + ")"
        )
    if claim == "blocking":
        parts = [f"{c['cell']}: {c['difference']:+.1f} steps (p={c['p']:.3f})" for c in v["cells"]]
        return f"{mark} (to_one_pursuer - random: " + "; ".join(parts) + ")"
    return f"{mark} ({v['lfg']:.2f} vs {v['random']:.2f}, p={v['p']:.3f})"


def _claims(rep: Report, r: dict[str, Any], sens: dict[str, Any] | None) -> None:
    from lfg.experiments.claims import CLAIMS

    rep.heading("The paper's claims under other human models")
    d = r["design"]
    own = [k for k, v in r.get("sources", {}).items() if v == "tables"]
    rep.text(
        (
            f"The run's own human model ({', '.join(own)}) is checked on the tables above (every "
            "cell, its seeds and sizes) and Fig. 7's tasks. "
            if own
            else ""
        )
        + f"The other columns play one design on fresh seeds: adversarial cells "
        f"{d['adversarial']} ({d['adversarial_games']} games), cooperative cells "
        f"{d['cooperative']} ({d['cooperative_games']} games), the edge task "
        f"({d['edge_tasks']} tasks). 'LFG' is the better of LFG_closest_pursuer and "
        "LFG_influential_pursuer in each cell. Adversarial: LFG must have longer games than "
        "each baseline in every cell, paired t-test p < 0.05. Cooperative: the LFG success "
        "rate minus to_target_goal's (McNemar); it holds when LFG is never significantly "
        "worse, is significantly ahead at the most goals, and the difference rises with m. "
        "Edge: per-task mean w_{i,r}, paired t-test. The last row checks the v1 artifact."
    )
    presets = r["presets"]
    header = ["claim", *presets]
    if sens:
        header.append("sensitivity sweeps (values where it holds)")
    rows = []
    for key, text in CLAIMS.items():
        row = [text] + [_claim_cell(p["verdicts"][key], key) for p in presets.values()]
        if sens:
            parts = []
            for sw in sens["sweeps"]:
                ok = [pt["value"] for pt in sw["points"] if pt["verdicts"][key]["holds"]]
                parts.append(
                    f"{sw['name']}: {ok or 'none'} of {[pt['value'] for pt in sw['points']]}"
                )
            row.append("; ".join(parts))
        rows.append(row)
    rep.table(header, rows)


def _sensitivity(rep: Report, r: dict[str, Any]) -> None:
    rep.heading("Sensitivity of the robot results to the human settings")
    rep.text(
        "Each human setting that is chosen or fitted (docs/game.md, docs/humans-fit.md) is "
        "swept with the others at their defaults, on the claims design. The figure shows "
        "each policy's result against each setting; the claims table above says where "
        "each claim holds."
    )
    rep.image("sensitivity.png", "Each policy's result against each human setting")


def _ablations(rep: Report, r: dict[str, Any]) -> None:
    rep.heading("What the LFG policies add to the paper's planner (ablations)")
    rep.text(
        "`flat`: when no action changes the objective, chase the point ahead of the target "
        "human (ours). `no followers`: whom LFG_influential_pursuer targets when nobody "
        "follows anybody (the graph's tie-break is human 0; 'closest' takes the nearest "
        "human). Each row is paired against the full policy on the same games."
    )
    for key, c in r["cells"].items():
        metric = "game time" if c["kind"] == "adversarial" else "success rate"
        rows = []
        for name, v in c["summary"].items():
            t = c["vs_full"].get(name)
            p = "" if t is None else t.get("p_ttest", t.get("p_mcnemar"))
            rows.append([name, f"{v:.2f}", "—" if t is None else f"{t['mean']:+.2f} (p={p:.3f})"])
        rep.text(f"{key} ({metric}):")
        rep.table(["policy", metric, "minus the full policy"], rows)


def build_report(results: dict[str, Any], cfg: Any) -> Report:
    rep = Report("Reproduction of 'Influencing Leading and Following in Human-Robot Teams'")
    rep.text(
        "The paper: Minae Kwon, Mengxi Li, Alexandre Bucquet and Dorsa Sadigh, Influencing "
        "Leading and Following in Human-Robot Teams, Robotics: Science and Systems (RSS) "
        "2019, doi:10.15607/RSS.2019.XV.075."
    )
    rep.text(
        f"Run: quick={cfg.quick}, shipped models={cfg.shipped}, recipe={cfg.recipe}, "
        f"humans={cfg.humans}, backend={cfg.backend}, planner horizon k={cfg.horizon}, "
        f"seed={cfg.seed}; "
        f"total wall time {results.get('wall_s', 0):.0f} s. Every number below was "
        "measured by this run; the paper's are printed beside them. Where they differ, "
        "docs/reproduction.md says why we think so."
    )
    for name, fn in (
        ("training", _training),
        ("table1", _table1),
        ("real", _real),
        ("fig7", _fig7),
        ("tables", _tables),
    ):
        if name in results:
            fn(rep, results[name])
    if "ablations" in results:
        _ablations(rep, results["ablations"])
    if "claims" in results:
        _claims(rep, results["claims"], results.get("sensitivity"))
    if "sensitivity" in results:
        _sensitivity(rep, results["sensitivity"])
    if "transfer" in results:
        _transfer(rep, results["transfer"])
    if "animations" in results:
        rep.heading("Fig. 9 and Fig. 10: example games")
        for kind, f in results["animations"]["files"].items():
            name = f.rsplit("/", 1)[-1]
            rep.image(name, f"{kind} task, LFG_influential_pursuer, graph edges as arrows")
    _timings(rep, results)
    return rep


def _timings(rep: Report, results: dict[str, Any]) -> None:
    """Per section: its jobs' compute time and the part of it spent compiling programs."""
    rows = []
    for name, r in results.items():
        if not isinstance(r, dict) or "jobs_s" not in r:
            continue
        c = r.get("jobs_compile_s")
        share = "—" if c is None or not r["jobs_s"] else f"{c:.0f} ({100 * c / r['jobs_s']:.0f} %)"
        rows.append([name, str(r.get("n_jobs", "—")), f"{r['jobs_s']:.0f}", share])
    if not rows:
        return
    rep.heading("Where the time went")
    rep.text(
        "Job time is summed over the workers' jobs (two workers share this run's cores); "
        "compiling is Python tracing and lowering plus XLA compilation, inside those jobs. "
        "A section read back from an earlier run keeps that run's times."
    )
    rep.table(["section", "jobs", "job time (s)", "of which compiling (s)"], rows)
