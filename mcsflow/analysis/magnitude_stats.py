"""Statistics of the moment magnitude Mw of AE events (Fig 8) and the Gutenberg-Richter b-value.

- Histogram: bins of width ``bin_width`` (default 0.2, the width of the paper's "most likely
  between -6.8 and -6.6") with edges on multiples of the width; the probability density is
  count / (N * width).
- Gaussian fit: ``scipy.optimize.curve_fit`` of A exp(-(m - mu)^2 / (2 sigma^2)) to the density
  at the bin centres, started from the sample mean and standard deviation; R^2 on the density.
  The most likely bin is the bin with the largest count (first one on a tie).
- Gutenberg-Richter: log10 N(>= M) = a - b M. The completeness magnitude Mc is found by
  maximum curvature (centre of the most populated bin of width ``gr_bin``, 0.1) plus
  ``mc_correction`` (default 0.0; Woessner and Wiemer 2005 suggest +0.2 for real catalogues);
  b is the Aki (1965) maximum-likelihood estimate for continuous magnitudes,
  b = log10(e) / (mean(M >= Mc) - Mc), with the Shi and Bolt (1982) standard error;
  a = log10 N(>= Mc) + b Mc. A least-squares slope of log10 N(>= M) over M >= Mc is reported
  beside it (``b_lsq``) as a check.

Fewer than ``MIN_EVENTS`` finite magnitudes give NaN results with a ``status`` (no exception).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

from mcsflow.analysis import reference

MIN_EVENTS = 5
LOG10E = math.log10(math.e)


@dataclass(frozen=True, slots=True)
class MwHistogram:
    """Histogram of Mw with its Gaussian fit (Fig 8)."""

    edges: np.ndarray
    counts: np.ndarray
    density: np.ndarray
    n: int
    mean: float
    std: float
    mw_min: float
    mw_max: float
    mu: float
    sigma: float
    amplitude: float
    r2: float
    mode_low: float
    mode_high: float
    status: str

    @property
    def centres(self) -> np.ndarray:
        """Bin centres, shape (n_bins,)."""
        return 0.5 * (self.edges[:-1] + self.edges[1:])

    def gaussian(self, m: np.ndarray) -> np.ndarray:
        """Fitted density at magnitudes ``m``."""
        return _gauss(np.asarray(m, dtype=np.float64), self.amplitude, self.mu, self.sigma)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready summary (arrays as lists) with the paper's values."""
        out = {k: v for k, v in asdict(self).items() if not isinstance(v, np.ndarray)}
        out["bin_edges"] = self.edges.tolist()
        out["counts"] = self.counts.tolist()
        out["paper"] = dict(reference.MW)
        return out


@dataclass(frozen=True, slots=True)
class GutenbergRichter:
    """log10 N(>= M) = a - b M above the completeness magnitude Mc."""

    a: float
    b: float
    b_err: float
    b_lsq: float
    mc: float
    n_above: int
    status: str
    method: str = field(default="Aki 1965 maximum likelihood; Mc by maximum curvature")

    def as_dict(self) -> dict[str, object]:
        """JSON-ready summary."""
        return asdict(self)


def _gauss(m: np.ndarray, amp: float, mu: float, sigma: float) -> np.ndarray:
    return amp * np.exp(-0.5 * ((m - mu) / sigma) ** 2)


def _edges(m: np.ndarray, width: float) -> np.ndarray:
    lo = math.floor(float(m.min()) / width + 1e-9) * width
    hi = math.ceil(float(m.max()) / width - 1e-9) * width
    if hi <= lo:
        hi = lo + width
    n = max(1, round((hi - lo) / width))
    return np.round(lo + width * np.arange(n + 1), 10)


def mw_histogram(mw: np.ndarray, *, bin_width: float = 0.2) -> MwHistogram:
    """Histogram and Gaussian fit of moment magnitudes (NaNs dropped); see the module doc."""
    if not bin_width > 0:
        raise ValueError(f"bin_width must be > 0, got {bin_width}")
    m = np.asarray(mw, dtype=np.float64)
    m = m[np.isfinite(m)]
    n = int(m.size)
    nan = math.nan
    if n == 0:
        empty = np.zeros(0)
        return MwHistogram(
            np.zeros(1),
            empty.astype(np.int64),
            empty,
            0,
            nan,
            nan,
            nan,
            nan,
            nan,
            nan,
            nan,
            nan,
            nan,
            nan,
            "no events with a finite Mw",
        )
    edges = _edges(m, bin_width)
    counts, _ = np.histogram(m, bins=edges)
    density = counts / (n * bin_width)
    k = int(np.argmax(counts))
    centres = 0.5 * (edges[:-1] + edges[1:])
    mean, std = float(m.mean()), float(m.std(ddof=1)) if n > 1 else nan
    base = dict(
        edges=edges,
        counts=counts.astype(np.int64),
        density=density,
        n=n,
        mean=mean,
        std=std,
        mw_min=float(m.min()),
        mw_max=float(m.max()),
        mode_low=float(edges[k]),
        mode_high=float(edges[k + 1]),
    )
    if n < MIN_EVENTS or counts.size < 3 or not std > 0:
        return MwHistogram(
            **base,
            mu=nan,
            sigma=nan,
            amplitude=nan,
            r2=nan,
            status=f"too few events or bins for a Gaussian fit ({n} events, {counts.size} bins)",
        )
    p0 = (float(density.max()), mean, std)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OptimizeWarning)
            popt, _ = curve_fit(
                _gauss,
                centres,
                density,
                p0=p0,
                bounds=([0.0, -np.inf, 1e-6 * bin_width], [np.inf, np.inf, np.inf]),
                maxfev=20000,
            )
    except (RuntimeError, ValueError) as err:
        return MwHistogram(
            **base, mu=nan, sigma=nan, amplitude=nan, r2=nan, status=f"Gaussian fit failed: {err}"
        )
    amp, mu, sigma = (float(v) for v in popt)
    pred = _gauss(centres, amp, mu, sigma)
    ss_res = float(((density - pred) ** 2).sum())
    ss_tot = float(((density - density.mean()) ** 2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else nan
    return MwHistogram(**base, mu=mu, sigma=sigma, amplitude=amp, r2=r2, status="ok")


def max_curvature_mc(mw: np.ndarray, *, bin_width: float = 0.1) -> float:
    """Completeness magnitude by maximum curvature: centre of the most populated bin."""
    m = np.asarray(mw, dtype=np.float64)
    m = m[np.isfinite(m)]
    if m.size == 0:
        return math.nan
    edges = _edges(m, bin_width)
    counts, _ = np.histogram(m, bins=edges)
    k = int(np.argmax(counts))
    return float(0.5 * (edges[k] + edges[k + 1]))


def cumulative_counts(mw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted distinct magnitudes M and N(>= M), for the Gutenberg-Richter plot."""
    m = np.sort(np.asarray(mw, dtype=np.float64)[np.isfinite(mw)])
    values, first = np.unique(m, return_index=True)
    return values, (m.size - first).astype(np.int64)


def b_value(
    mw: np.ndarray,
    *,
    mc: float | None = None,
    gr_bin: float = 0.1,
    mc_correction: float = 0.0,
) -> GutenbergRichter:
    """Gutenberg-Richter a and b above Mc (Aki's maximum likelihood); see the module doc."""
    m = np.asarray(mw, dtype=np.float64)
    m = m[np.isfinite(m)]
    nan = math.nan
    if m.size < MIN_EVENTS:
        return GutenbergRichter(
            nan,
            nan,
            nan,
            nan,
            nan,
            int(m.size),
            f"too few events for a b-value ({m.size} < {MIN_EVENTS})",
        )
    mc_used = (max_curvature_mc(m, bin_width=gr_bin) if mc is None else float(mc)) + (
        mc_correction if mc is None else 0.0
    )
    above = m[m >= mc_used]
    n = int(above.size)
    if n < MIN_EVENTS:
        return GutenbergRichter(
            nan,
            nan,
            nan,
            nan,
            mc_used,
            n,
            f"too few events above Mc = {mc_used:.3f} ({n} < {MIN_EVENTS})",
        )
    excess = float(above.mean()) - mc_used
    if not excess > 0:
        return GutenbergRichter(nan, nan, nan, nan, mc_used, n, "all magnitudes equal Mc")
    b = LOG10E / excess
    b_err = 2.30 * b * b * float(np.sqrt(((above - above.mean()) ** 2).sum() / (n * (n - 1))))
    a = math.log10(n) + b * mc_used
    values, counts = cumulative_counts(above)
    b_lsq = float(-np.polyfit(values, np.log10(counts), 1)[0]) if values.size >= 2 else nan
    return GutenbergRichter(a, b, b_err, b_lsq, mc_used, n, "ok")


def catalog_note(truncated: np.ndarray | None, mw: np.ndarray) -> str:
    """One line on what the Mw statistics keep and leave out of an AE catalog.

    ``truncated``: the catalog's flag (0 complete, 1 cut by W_max, 2 cut by the end of the run;
    ``None`` for a catalog without it).  Truncated events are kept (their M0 is a lower bound);
    events without a finite Mw (M0 = 0) are left out.
    """
    m = np.asarray(mw, dtype=np.float64)
    n = int(m.size)
    dropped = int(np.sum(~np.isfinite(m)))
    text = f"Mw statistics: {n - dropped} of {n} events"
    if dropped:
        text += f" ({dropped} without a finite Mw left out)"
    if truncated is not None:
        t = np.asarray(truncated)
        text += (
            f"; kept {int(np.sum(t == 1))} cut by W_max and {int(np.sum(t == 2))} cut by the end "
            "of the run (M0 a lower bound)"
        )
    return text
