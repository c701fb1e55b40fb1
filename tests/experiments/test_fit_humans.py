"""The fit of the follow onset and the social pull (lfg fit humans)."""

import json

import numpy as np
import pytest

from lfg.cli.main import main
from lfg.data.pedestrians import PairSamples, TurnSamples
from lfg.errors import LfgError
from lfg.experiments.fit_humans import _match, fit_onset, fit_slope


def test_the_onset_fit_recovers_the_thresholds_that_made_the_labels():
    rng = np.random.default_rng(0)
    dist = rng.uniform(0, 8, 20000)
    align = rng.uniform(-1, 1, 20000)
    inside = (dist < 2.5) & (align > 0.3)
    together = np.where(inside, rng.random(20000) < 0.7, rng.random(20000) < 0.02)
    rule = fit_onset(PairSamples(dist, align, together))
    assert rule.range_m == pytest.approx(2.5, abs=0.25)
    assert rule.align_cos == pytest.approx(0.3, abs=0.05)
    assert rule.p_follow == pytest.approx(0.7, abs=0.03)
    with pytest.raises(LfgError, match="together"):
        fit_onset(PairSamples(dist, align, np.zeros_like(together)))


def test_the_slope_fit_recovers_beta():
    rng = np.random.default_rng(1)
    n = 5000
    seg = np.repeat(np.arange(n), 2)
    dist = rng.uniform(0.5, 5, 2 * n)
    sin_rel = rng.uniform(-1, 1, 2 * n)
    ts = TurnSamples(np.zeros(n), seg, dist, sin_rel)
    pull = ts.pull(3.0)
    ts = TurnSamples(0.2 * pull + rng.normal(0, 0.05, n), seg, dist, sin_rel)
    s = fit_slope(ts, 3.0)
    assert s.beta == pytest.approx(0.2, abs=3 * s.se) and s.n == n and s.se < 0.01


def test_matching_interpolates_and_stops_at_the_grid_ends():
    assert _match(0.15, (0.0, 10.0), [0.1, 0.2]) == pytest.approx(5.0)
    assert _match(-0.5, (0.0, 10.0), [0.1, 0.2]) == 0.0
    assert _match(0.9, (0.0, 10.0), [0.1, 0.2]) == 10.0


def test_fit_humans_cli_writes_a_preset_file_that_loads(tmp_path, capsys):
    out, rep = tmp_path / "fitted.json", tmp_path / "report.json"
    argv = ["fit", "humans", "--sim-games", "3", "--out", str(out), "--report", str(rep)]
    assert main(argv) == 0
    fitted = json.loads(out.read_text())
    from lfg.humans.presets import load_humans
    from lfg.humans.task import TaskHumans

    p = load_humans(out)
    # The default preset is this fit (onset from real data, which the few simulated games
    # do not touch).
    assert p.humans.follow_rule.range == fitted["follow_rule"]["range"]
    assert TaskHumans().follow_rule.range == fitted["follow_rule"]["range"]
    assert TaskHumans().follow_rule.align_cos == fitted["follow_rule"]["align_cos"]
    report = json.loads(rep.read_text())
    assert [r["held_out"] for r in report["onset"]["loso"]] == ["seq_eth", "seq_hotel", "zara01"]
    assert "held out zara01" in capsys.readouterr().out
    assert main(["fit", "humans", "--out", str(tmp_path / "x.txt")]) == 2
