"""Mw histogram + Gaussian fit (Fig 8) and the Gutenberg-Richter b-value on synthetic samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.analysis import b_value, mw_histogram
from mcsflow.analysis.magnitude_stats import cumulative_counts, max_curvature_mc


def test_gaussian_recovered_from_normal_sample(rng: np.random.Generator) -> None:
    """n = 5000 from N(-6.7, 0.25): mu within 0.02, sigma within 5 %, R^2 > 0.97."""
    m = rng.normal(-6.7, 0.25, 5000)
    h = mw_histogram(m, bin_width=0.2)
    assert h.status == "ok"
    assert h.mu == pytest.approx(-6.7, abs=0.02)
    assert h.sigma == pytest.approx(0.25, rel=0.05)
    assert h.r2 > 0.97
    assert (h.mode_low, h.mode_high) == pytest.approx((-6.8, -6.6))
    assert h.counts.sum() == 5000
    assert float((h.density * 0.2).sum()) == pytest.approx(1.0)
    # edges on multiples of the width
    assert np.allclose(h.edges / 0.2, np.round(h.edges / 0.2))


def test_histogram_fine_bins_and_nans(rng: np.random.Generator) -> None:
    m = np.r_[rng.normal(-7.0, 0.1, 3000), [np.nan] * 10]
    h = mw_histogram(m, bin_width=0.05)
    assert h.n == 3000
    assert h.mu == pytest.approx(-7.0, abs=0.01)
    assert h.sigma == pytest.approx(0.1, rel=0.05)


def test_histogram_degenerate_inputs() -> None:
    h = mw_histogram(np.array([]))
    assert h.n == 0 and "no events" in h.status
    h = mw_histogram(np.array([-6.7, -6.65, -6.71]))
    assert math.isnan(h.mu) and "too few" in h.status
    assert h.mode_low == pytest.approx(-6.8)
    with pytest.raises(ValueError, match="bin_width"):
        mw_histogram(np.array([1.0]), bin_width=0.0)


def test_b_value_known_mc(rng: np.random.Generator) -> None:
    """GR with b = 1.2 above Mc = -7.5 (exponential magnitudes): within 3 standard errors."""
    b_true, mc = 1.2, -7.5
    m = mc + rng.exponential(math.log10(math.e) / b_true, 5000)
    gr = b_value(m, mc=mc)
    assert gr.status == "ok" and gr.n_above == 5000
    assert gr.b_err == pytest.approx(b_true / math.sqrt(5000), rel=0.1)
    assert abs(gr.b - b_true) < 3 * gr.b_err
    assert gr.a == pytest.approx(math.log10(5000) + gr.b * mc)
    assert gr.b_lsq == pytest.approx(b_true, rel=0.1)


def test_b_value_max_curvature(rng: np.random.Generator) -> None:
    """Incomplete below Mc (a rising ramp), GR above: Mc by maximum curvature, b within 5 %."""
    b_true, mc = 1.0, -7.0
    above = mc + rng.exponential(math.log10(math.e) / b_true, 8000)
    below = mc - 0.6 * np.sqrt(rng.uniform(0, 1, 1500))  # fewer events further below Mc
    gr = b_value(np.r_[above, below])
    assert gr.mc == pytest.approx(mc + 0.05, abs=0.1)
    assert gr.b == pytest.approx(b_true, rel=0.05)
    assert max_curvature_mc(above) == pytest.approx(mc + 0.05, abs=1e-9)


def test_b_value_too_few() -> None:
    gr = b_value(np.array([-7.0, -6.9]))
    assert math.isnan(gr.b) and "too few" in gr.status


def test_cumulative_counts() -> None:
    m, n = cumulative_counts(np.array([-7.0, -6.0, -7.0, -6.5]))
    assert m.tolist() == [-7.0, -6.5, -6.0]
    assert n.tolist() == [4, 2, 1]
