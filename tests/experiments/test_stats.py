import numpy as np

from lfg.experiments.stats import (
    paired_difference,
    paired_rate_difference,
    summarize,
    summarize_rate,
)


def test_summaries():
    s = summarize(np.array([1.0, 2.0, 3.0, 4.0]))
    assert s["mean"] == 2.5 and s["ci95_low"] < 2.5 < s["ci95_high"]
    r = summarize_rate(np.array([True] * 30 + [False] * 70))
    assert r["rate"] == 0.3 and 0.2 < r["ci95_low"] < 0.3 < r["ci95_high"] < 0.41


def test_paired_tests_detect_a_shift_and_not_noise():
    rng = np.random.default_rng(0)
    base = rng.normal(300, 50, 200)
    shifted = base + 20 + rng.normal(0, 5, 200)
    d = paired_difference(shifted, base)
    assert d["significant"] and 18 < d["mean"] < 22
    same = paired_difference(base, base)
    assert not same["significant"] and same["p_ttest"] == 1.0
    a = np.array([True] * 40 + [False] * 60)
    b = np.array([True] * 10 + [False] * 90)
    assert paired_rate_difference(a, b)["significant"]
    assert not paired_rate_difference(a, a)["significant"]
