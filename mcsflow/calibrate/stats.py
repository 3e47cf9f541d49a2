"""Ensemble statistics: mean, sample standard deviation and the 95 % interval of the mean."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats


def describe(values: np.ndarray) -> dict[str, Any]:
    """``{"mean", "std", "ci95": [lo, hi], "n"}`` of the finite values.

    ``std`` is the sample standard deviation (ddof = 1) of the members; ``ci95`` is the
    Student-t 95 % confidence interval of the ensemble mean, mean ± t(0.975, n-1) std / sqrt(n).
    With one member std and the interval are NaN; with none everything is NaN.
    """
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return {"mean": math.nan, "std": math.nan, "ci95": [math.nan, math.nan], "n": 0}
    mean = float(v.mean())
    if n == 1:
        return {"mean": mean, "std": math.nan, "ci95": [math.nan, math.nan], "n": 1}
    std = float(v.std(ddof=1))
    half = float(stats.t.ppf(0.975, n - 1)) * std / math.sqrt(n)
    return {"mean": mean, "std": std, "ci95": [mean - half, mean + half], "n": n}
