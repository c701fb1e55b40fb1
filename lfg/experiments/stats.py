"""Summary statistics with spread, and paired comparisons of policies on the same seeds."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats


def summarize(x: np.ndarray) -> dict[str, float]:
    """Mean, standard deviation, and the 95% t-interval of the mean."""
    x = np.asarray(x, np.float64)
    n = len(x)
    mean = float(x.mean())
    sd = float(x.std(ddof=1)) if n > 1 else 0.0
    half = float(stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)) if n > 1 else float("nan")
    return {"n": n, "mean": mean, "std": sd, "ci95_low": mean - half, "ci95_high": mean + half}


def summarize_rate(x: np.ndarray) -> dict[str, float]:
    """Success rate with its 95% Wilson interval."""
    x = np.asarray(x, bool)
    n, k = len(x), int(x.sum())
    p = k / n
    z = 1.959963984540054
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return {"n": n, "rate": p, "ci95_low": centre - half, "ci95_high": centre + half}


def paired_difference(a: np.ndarray, b: np.ndarray) -> dict[str, Any]:
    """a - b on the same games: mean, 95% t-interval, paired t-test and Wilcoxon p-values."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    d = a - b
    out = summarize(d)
    if np.allclose(d, 0):
        out.update(p_ttest=1.0, p_wilcoxon=1.0)
    else:
        out["p_ttest"] = float(stats.ttest_rel(a, b).pvalue)
        out["p_wilcoxon"] = float(stats.wilcoxon(a, b).pvalue)
    out["significant"] = bool(out["p_ttest"] < 0.05)
    return out


def paired_rate_difference(a: np.ndarray, b: np.ndarray) -> dict[str, Any]:
    """Success of a minus success of b on the same games, with McNemar's exact test."""
    a = np.asarray(a, bool)
    b = np.asarray(b, bool)
    only_a = int((a & ~b).sum())
    only_b = int((~a & b).sum())
    n = only_a + only_b
    p = 1.0 if n == 0 else float(stats.binomtest(only_a, n, 0.5).pvalue)
    out = summarize(a.astype(float) - b.astype(float))
    out.update(only_a=only_a, only_b=only_b, p_mcnemar=p, significant=bool(p < 0.05))
    return out
