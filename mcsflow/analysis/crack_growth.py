"""Crack growth law (eq 22): cumulative crack count against time step.

The paper prints y = a + b exp((x + c) / d) (y: cracks, x: step). b and c trade off exactly
(only b exp(c/d) is identifiable), so this module fits

    y = a + B exp(x / d),        B = b exp(c / d)

Method: for a fixed d the model is linear in (a, B), so the residual sum of squares is
profiled over log d on a bounded interval (a grid, then a bounded 1-D minimisation); the best
(a, B, d) seeds ``scipy.optimize.curve_fit`` on the scaled problem (x / x_max), which polishes all
three and gives their standard errors. R^2 = 1 - SS_res / SS_tot.

A record with too few distinct crack counts cannot identify three parameters: the result then
carries NaN parameters and a ``status`` saying why (never an exception).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr
from scipy.optimize import OptimizeWarning, curve_fit, minimize_scalar

from mcsflow.analysis import reference

#: Smallest number of distinct crack counts for a fit (3 parameters + 1).
MIN_DISTINCT = 4

#: Search interval of d as multiples of the step span of the data.
D_BOUNDS = (1.0e-3, 1.0e2)


@dataclass(frozen=True, slots=True)
class GrowthFit:
    """Fit of y = a + B exp(x / d) (eq 22, identifiable form); NaN when not identifiable."""

    a: float
    B: float
    d: float
    r2: float
    a_err: float
    B_err: float
    d_err: float
    n_points: int
    x_start: int
    x_end: int
    status: str

    @property
    def ok(self) -> bool:
        """True when the parameters are finite (``status`` may still carry a caveat)."""
        return math.isfinite(self.d) and math.isfinite(self.B) and math.isfinite(self.a)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Model crack count at steps ``x``."""
        return self.a + self.B * np.exp(np.asarray(x, dtype=np.float64) / self.d)

    def paper_b(self, c: float = reference.EQ22["c"]) -> float:
        """The paper's b for a given shift c (B = b exp(c/d) => b = B exp(-c/d))."""
        return self.B * math.exp(-c / self.d) if self.ok else math.nan

    def as_dict(self) -> dict[str, float | int | str]:
        """Plain dict with the paper's values for comparison."""
        out: dict[str, float | int | str] = asdict(self)
        out["paper"] = {**reference.EQ22, "B": reference.EQ22_B}  # type: ignore[assignment]
        out["b_at_paper_c"] = self.paper_b()
        return out


def _nan_fit(n: int, x0: int, x1: int, status: str) -> GrowthFit:
    nan = math.nan
    return GrowthFit(nan, nan, nan, nan, nan, nan, nan, n, x0, x1, status)


def _linear_ab(u: np.ndarray, y: np.ndarray, dd: float) -> tuple[float, float, float]:
    """Least-squares (a, B) for fixed scaled d, and the residual sum of squares."""
    g = np.exp(u / dd - 1.0 / dd)  # exp((u - 1)/dd): bounded by 1 on u <= 1 (no overflow)
    design = np.column_stack([np.ones_like(u), g])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    res = y - design @ coef
    return float(coef[0]), float(coef[1]), float(res @ res)


def fit_growth(step: np.ndarray, cracks: np.ndarray) -> GrowthFit:
    """Fit eq 22 (identifiable form) to cumulative crack counts.

    Parameters
    ----------
    step:
        Time step of each sample, shape (n,), increasing.
    cracks:
        Cumulative crack count at each sample, shape (n,).

    Returns
    -------
    :class:`GrowthFit`; ``status != "ok"`` (NaN parameters) if there are fewer than
    ``MIN_DISTINCT`` distinct counts, the steps do not span an interval, or the fit fails.
    """
    x = np.asarray(step, dtype=np.float64)
    y = np.asarray(cracks, dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = int(x.size)
    x0 = int(x.min()) if n else -1
    x1 = int(x.max()) if n else -1
    distinct = int(np.unique(y).size)
    if n < MIN_DISTINCT or distinct < MIN_DISTINCT:
        return _nan_fit(
            n, x0, x1, f"too few points: {distinct} distinct crack counts, need {MIN_DISTINCT}"
        )
    span = float(x.max())
    if span <= 0 or np.ptp(x) <= 0:
        return _nan_fit(n, x0, x1, "steps do not span an interval")
    u = x / span  # scaled step in (.., 1]
    lo, hi = (math.log(D_BOUNDS[0]), math.log(D_BOUNDS[1]))
    grid = np.linspace(lo, hi, 121)
    rss = np.array([_linear_ab(u, y, math.exp(g))[2] for g in grid])
    k = int(np.argmin(rss))
    left, right = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    if right > left:
        best = minimize_scalar(
            lambda g: _linear_ab(u, y, math.exp(g))[2], bounds=(left, right), method="bounded"
        )
        g_best = float(best.x)
    else:
        g_best = float(grid[k])
    dd = math.exp(g_best)
    a0, b0s, _ = _linear_ab(u, y, dd)  # b0s multiplies exp((u-1)/dd)

    def model(uu: np.ndarray, a: float, bs: float, ld: float) -> np.ndarray:
        dscaled = math.exp(ld) if np.isscalar(ld) else np.exp(ld)
        return a + bs * np.exp((uu - 1.0) / dscaled)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)
            popt, pcov = curve_fit(
                model,
                u,
                y,
                p0=(a0, b0s, g_best),
                bounds=([-np.inf, -np.inf, lo], [np.inf, np.inf, hi]),
                maxfev=20000,
            )
    except (RuntimeError, ValueError) as err:
        return _nan_fit(n, x0, x1, f"fit failed: {err}")
    a, bs, ld = (float(p) for p in popt)
    dscaled = math.exp(ld)
    d = dscaled * span
    # y = a + bs exp((x/span - 1)/dscaled) = a + [bs exp(-1/dscaled)] exp(x/d)
    B = bs * math.exp(-1.0 / dscaled)
    perr = (
        np.sqrt(np.clip(np.diag(pcov), 0.0, np.inf))
        if np.all(np.isfinite(pcov))
        else (np.full(3, np.nan))
    )
    d_err = d * float(perr[2])
    # var(B) from bs and ld (first order): dB/dbs = exp(-1/ds), dB/dld = B / ds
    jac = np.array([0.0, math.exp(-1.0 / dscaled), B / dscaled])
    B_err = (
        float(math.sqrt(max(jac @ pcov @ jac, 0.0))) if np.all(np.isfinite(pcov)) else (math.nan)
    )
    pred = model(u, a, bs, ld)
    ss_res = float(((y - pred) ** 2).sum())
    ss_tot = float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else math.nan
    status = "ok"
    if abs(ld - lo) < 1e-6 or abs(ld - hi) < 1e-6:
        status = (
            f"d at its search bound ({D_BOUNDS[0]:g}..{D_BOUNDS[1]:g} x step span): "
            "growth is not exponential over this record"
        )
    return GrowthFit(a, B, d, r2, float(perr[0]), B_err, d_err, n, x0, x1, status)


def cumulative_cracks(history: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """(step, cumulative tensile + shear crack count) per history sample."""
    step = np.asarray(history["step"].values, dtype=np.int64)
    total = np.asarray(history["cracks_tensile"].values, dtype=np.int64) + np.asarray(
        history["cracks_shear"].values, dtype=np.int64
    )
    return step, total


def growth_law(history: xr.Dataset, *, stop_step: int | None = None) -> GrowthFit:
    """Fit eq 22 to a run's ``history`` (all samples, or those with step <= ``stop_step``)."""
    step, total = cumulative_cracks(history)
    if stop_step is not None:
        keep = step <= stop_step
        step, total = step[keep], total[keep]
    return fit_growth(step, total)
