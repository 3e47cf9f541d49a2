"""Eq 22 fit in the identifiable form y = a + B exp(x / d): known parameters recovered."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.analysis import fit_growth
from mcsflow.analysis import reference as ref

paper_amp = ref.EQ22_B  # B = b exp(c / d) of the printed law


def paper_law(x: np.ndarray) -> np.ndarray:
    return ref.EQ22["a"] + paper_amp * np.exp(x / ref.EQ22["d"])


def test_identifiable_form_is_the_printed_law() -> None:
    """The printed eq 22, y = −37.65 + 0.056 exp((x + 1721.5)/16402.1) (paper-equations.md),
    evaluated term by term from the printed numbers, equals the fitted form a + B exp(x/d) at
    every step of a paper-scale run (so B = b exp(c/d), not b exp(−c/d) or b)."""
    x = np.linspace(0.0, 150_000.0, 31)
    printed = -37.65 + 0.056 * np.exp((x + 1721.5) / 16402.1)
    np.testing.assert_allclose(paper_law(x), printed, rtol=1e-12)
    assert paper_amp / 0.056 == pytest.approx(1.11, abs=0.005)  # exp(0.105): the shift matters


def test_exact_data_recovered() -> None:
    x = np.arange(0, 150_001, 500.0)
    f = fit_growth(x, paper_law(x))
    assert f.status == "ok"
    assert f.d == pytest.approx(ref.EQ22["d"], rel=1e-6)
    assert float(f.B) == pytest.approx(paper_amp, rel=1e-5)
    assert f.a == pytest.approx(ref.EQ22["a"], abs=1e-4)
    assert f.r2 == pytest.approx(1.0, abs=1e-12)
    # with the paper's shift c the paper's b comes back
    assert f.paper_b() == pytest.approx(ref.EQ22["b"], rel=1e-5)


def test_noisy_integer_counts_recovered(rng: np.random.Generator) -> None:
    """Counts rounded to integers with N(0, 3) noise: d within 1 %, B within 3 %, a within 1."""
    x = np.arange(0, 150_001, 50.0)
    y = np.round(paper_law(x) + rng.normal(0.0, 3.0, x.size))
    f = fit_growth(x, y)
    assert f.ok and f.status == "ok"
    assert f.d == pytest.approx(ref.EQ22["d"], rel=0.01)
    assert float(f.B) == pytest.approx(paper_amp, rel=0.03)
    assert f.a == pytest.approx(ref.EQ22["a"], abs=1.0)
    assert f.r2 > 0.99
    assert abs(f.d - ref.EQ22["d"]) < 5 * f.d_err  # the standard error is meaningful


def test_other_scale_recovered() -> None:
    x = np.arange(0, 20) * 1000.0
    f = fit_growth(x, 5.0 + 2.0 * np.exp(x / 4000.0))
    assert (f.a, f.B, f.d) == pytest.approx((5.0, 2.0, 4000.0), rel=1e-6)


@pytest.mark.parametrize(
    ("x", "y"),
    [
        (np.array([0.0, 100.0, 200.0]), np.array([0.0, 1.0, 3.0])),  # 3 points
        (np.arange(50.0), np.zeros(50)),  # no cracks at all
        (np.arange(50.0), np.r_[np.zeros(48), 1.0, 1.0]),  # one crack
        (np.zeros(0), np.zeros(0)),  # empty
    ],
)
def test_too_few_points_nan_not_crash(x: np.ndarray, y: np.ndarray) -> None:
    f = fit_growth(x, y)
    assert not f.ok
    assert math.isnan(f.d) and math.isnan(f.B) and math.isnan(f.r2)
    assert "too few" in f.status
    assert math.isnan(f.paper_b())


def test_linear_growth_flags_search_bound() -> None:
    x = np.arange(0, 100_000, 100.0)
    f = fit_growth(x, 0.01 * x)
    assert f.r2 > 0.999  # an exponential with huge d is a line: the fit still describes it
    assert "bound" in f.status
