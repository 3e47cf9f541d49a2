"""Ensemble statistics: mean, sample standard deviation and the 95 % interval of the mean, for
independent members and for members grouped by specimen (loading paths)."""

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


def describe_grouped(values: np.ndarray, groups: np.ndarray) -> dict[str, Any]:
    """:func:`describe` for members that come in groups sharing one specimen (the loading paths
    of one seed): ``{"mean", "std", "ci95": [lo, hi], "n", "specimens", "specimen_std"}``.

    The members of one group are not independent draws, so the interval is built from the
    groups: ``mean`` is the mean of the group means (the member mean when every group has as
    many finite values), ``specimen_std`` the sample standard deviation of the group means, and
    ``ci95`` = mean ± t(0.975, K-1) specimen_std / sqrt(K) over the K groups with a finite
    value. ``std`` and ``n`` stay those of the members (the spread a single run shows). With
    one group the interval is NaN: one specimen says nothing about the next.
    """
    v = np.asarray(values, dtype=np.float64)
    g = np.asarray(groups)
    ok = np.isfinite(v)
    v, g = v[ok], g[ok]
    members = describe(v)
    labels = np.unique(g)
    k = int(labels.size)
    nan2 = [math.nan, math.nan]
    if k == 0:
        return members | {"specimens": 0, "specimen_std": math.nan}
    means = np.array([v[g == label].mean() for label in labels])
    mean = float(means.mean())
    if k == 1:
        return members | {"mean": mean, "ci95": nan2, "specimens": 1, "specimen_std": math.nan}
    sd = float(means.std(ddof=1))
    half = float(stats.t.ppf(0.975, k - 1)) * sd / math.sqrt(k)
    out = {"mean": mean, "ci95": [mean - half, mean + half], "specimens": k, "specimen_std": sd}
    return members | out


def pooled_within(values: np.ndarray, groups: np.ndarray) -> dict[str, Any]:
    """``{"std", "groups", "dof"}``: the pooled standard deviation within groups.

    std = sqrt(sum over groups of sum (v - group mean)² / sum over groups of (n_g - 1)), over
    the finite values, from the groups with at least two of them (``groups``: one label per
    value). It is the spread that remains when the group is fixed, e.g. between the loading
    paths of one specimen. NaN (and 0 groups) when no group has two finite values.
    """
    v = np.asarray(values, dtype=np.float64)
    g = np.asarray(groups)
    ok = np.isfinite(v)
    v, g = v[ok], g[ok]
    ss = 0.0
    dof = 0
    used = 0
    for label in np.unique(g):
        x = v[g == label]
        if x.size < 2:
            continue
        ss += float(np.sum((x - x.mean()) ** 2))
        dof += int(x.size) - 1
        used += 1
    if dof == 0:
        return {"std": math.nan, "groups": 0, "dof": 0}
    return {"std": math.sqrt(ss / dof), "groups": used, "dof": dof}
