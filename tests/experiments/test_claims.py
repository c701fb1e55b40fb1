"""Claims verdicts, chosen cells, the process backend and the ablation settings."""

import numpy as np
import pytest

from lfg.errors import LfgError
from lfg.experiments.backend import LocalBackend, ProcessBackend
from lfg.experiments.claims import SWEEPS, get_setting, verdicts, with_setting
from lfg.experiments.reproduce import ReproduceConfig, Sizes, _cells, parse_cells
from lfg.experiments.tasks import run_policy_job
from lfg.humans.presets import from_dict, load_humans


def adv(times):
    return {"game_time": list(times)}


def coop(succ):
    return {"success": list(succ)}


def fake_result(lfg_time, coop_small, coop_big, edge_gap):
    rng = np.random.default_rng(0)
    base = rng.integers(100, 300, 40)
    cells = {
        "adversarial:4:2": {
            "kind": "adversarial",
            "n": 4,
            "m": 2,
            "raw": {
                "LFG_closest_pursuer": adv(base + lfg_time + rng.integers(0, 3, 40)),
                "LFG_influential_pursuer": adv(base),
                "random": adv(base),
                "to_one_pursuer": adv(base + 1),
                "to_farthest_goal": adv(base),
            },
        },
    }
    for m, d in ((2, coop_small), (5, coop_big)):
        ttg = rng.random(200) < 0.4
        lfg = ttg.copy()
        k = int(abs(d) * 200)
        idx = np.where(~ttg)[0][:k] if d > 0 else np.where(ttg)[0][:k]
        lfg[idx] = d > 0
        cells[f"cooperative:4:{m}"] = {
            "kind": "cooperative",
            "n": 4,
            "m": m,
            "raw": {
                "LFG_closest_pursuer": coop(lfg),
                "LFG_influential_pursuer": coop(lfg),
                "to_target_goal": coop(ttg),
            },
        }
    w = rng.uniform(0.1, 0.3, 6)
    return {"cells": cells, "edge": {"LFG": list(w + edge_gap), "random": list(w)}}


def test_verdicts_follow_the_paired_tests():
    good = verdicts(fake_result(40, 0.0, 0.15, 0.3))
    assert good["adversarial"]["holds"] and good["adversarial"]["cells"][0]["policy"] == (
        "LFG_closest_pursuer"
    )
    assert good["cooperative"]["holds"] and good["cooperative"]["slope_per_goal"] > 0
    assert good["edge"]["holds"]
    bad = verdicts(fake_result(0, 0.0, -0.2, 0.0))
    assert not bad["adversarial"]["holds"]
    assert not bad["cooperative"]["competitive"] and not bad["cooperative"]["holds"]
    assert not bad["edge"]["holds"]
    # A positive slope alone is no advantage: +0.02 at the largest m is not significant.
    weak = verdicts(fake_result(40, 0.0, 0.02, 0.3))["cooperative"]
    assert weak["slope_per_goal"] > 0 and weak["competitive"]
    assert not weak["advantage_at_max_m"] and not weak["holds"]


def test_the_planner_verdict_separates_baselines_from_the_papers_rows():
    res = fake_result(40, 0.0, 0.15, 0.3)
    assert not verdicts(res)["planner"]["played"]  # no extra rows: nothing to judge
    raw = res["cells"]["adversarial:4:2"]["raw"]
    base = np.array(raw["random"]["game_time"])
    # Ours: +20 steps over every baseline, about 20 below LFG_closest_pursuer's +40.
    raw["LFG_plan_closest"] = adv(base + 20 + np.arange(40) % 3)
    w = np.array(res["edge"]["random"])
    res["edge"]["LFG_plan_edge"] = list(w + 0.5 + np.arange(6) * 0.01)
    res["edge"]["lead_from_ahead"] = list(w + 0.1)
    v = verdicts(res)["planner"]
    cells = {c["cell"]: c for c in v["cells"]}
    assert set(cells) == {"adversarial:4:2", "edge"}  # cooperative cells had no extra row
    a = cells["adversarial:4:2"]
    assert a["beats_baselines"] and not a["beats_all"]
    assert a["worst_rival"] == "LFG_closest_pursuer" and a["worst_margin"] < -15
    e = cells["edge"]
    assert e["beats_all"] and set(e["tests"]) == {"LFG", "random", "lead_from_ahead"}
    assert v["cells_holding"] == 1 and v["cells_beating_baselines"] == 2 and not v["holds"]


def test_cached_verdicts_are_recomputed_from_the_games():
    from lfg.experiments.claims import refresh_verdicts

    pr = fake_result(40, 0.0, 0.02, 0.3)
    pr["verdicts"] = {"cooperative": {"holds": True}}  # as cached under an older criterion
    res = refresh_verdicts({"claims": {"presets": {"default": pr}}})
    assert res["claims"]["presets"]["default"]["verdicts"] == verdicts(pr)


def test_cells_parse_and_bad_ones_name_the_format():
    assert parse_cells(("adversarial:4:2", "cooperative:4:3")) == [
        ("adversarial", 4, 2),
        ("cooperative", 4, 3),
    ]
    for bad in ("adversarial:4", "coop:4:2", "adversarial:x:2", "adversarial:2:2", "a:4:2:1"):
        with pytest.raises(LfgError, match="cells"):
            parse_cells((bad,))
    cfg = ReproduceConfig(out="x", cells=("adversarial:5:3", "cooperative:4:6"), games=7)
    assert _cells(Sizes(), cfg) == [("III", "adversarial", 5, 3, 7), ("IV", "cooperative", 4, 6, 7)]
    assert all(c[-1] == 9 for c in _cells(Sizes(), ReproduceConfig(out="x", games=9)))
    with pytest.raises(LfgError, match="games"):
        ReproduceConfig(out="x", games=0)


def test_every_sweep_names_a_setting_of_the_default_preset_and_includes_its_value():
    base = load_humans("default").to_dict()
    for sw in SWEEPS:
        default = get_setting(base, sw.name)
        assert default is None or any(np.isclose(v, default) for v in sw.values), sw.name
        for v in sw.values:
            p = from_dict(with_setting(base, sw.name, v))  # every value is a valid model
            assert get_setting(p.to_dict(), sw.name) == pytest.approx(v)
    assert get_setting(base, "target_rule.weight") == 0.0
    assert get_setting(base, "body_radius") == 3.0  # the game's, where the preset has none


def test_the_process_backend_gives_the_local_results_and_planner_settings_reach_the_policy():
    h = load_humans("default").to_dict()
    jobs = [
        ("cooperative", 3, 2, 3, 7, "to_target_goal", None, 20, 80, h),
        ("adversarial", 3, 2, 3, 7, "random", None, 20, 80, h),
    ]
    local = LocalBackend().map(run_policy_job, jobs)
    backend = ProcessBackend(workers=2)
    try:
        assert backend.map(run_policy_job, jobs) == local
    finally:
        backend.close()
    from lfg.model.checkpoint import load_model
    from lfg.models import shipped_model_path
    from lfg.planning.lfg_policy import LFGPolicy
    from lfg.planning.registry import make_policy

    model = load_model(shipped_model_path("3p"))
    pol = make_policy(
        "LFG_influential_pursuer", "adversarial", model, flat=0.0, no_followers="closest"
    )
    assert (
        isinstance(pol, LFGPolicy) and float(pol.flat) == 0.0 and pol.no_followers_name == "closest"
    )
    with pytest.raises(LfgError, match="no_followers"):
        make_policy("LFG_influential_pursuer", "adversarial", model, no_followers="x")
