"""Closed-form eigenvalues (eqs 19-20 with the fixes) against numpy.linalg.eigvalsh."""

from __future__ import annotations

import numpy as np
import pytest

from mcsflow.ae.eigen import cubic_coefficients, eig_sym2, eig_sym3, eigvals_sym3

RNG_SEED = 20240601


def _sym_from_eigs(eigs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return (q * eigs) @ q.T


def _check(ms: np.ndarray, rtol: float) -> None:
    got = eigvals_sym3(ms)
    ref = np.linalg.eigvalsh(ms)[:, ::-1]
    scale = np.abs(ms).max(axis=(1, 2))[:, None]
    assert np.all(np.abs(got - ref) <= rtol * scale + 1e-300)


def test_cubic_coefficients_are_the_characteristic_polynomial() -> None:
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(50):
        a = rng.normal(size=(3, 3))
        m = (a + a.T) / 2
        coeff = cubic_coefficients(m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[1, 2], m[0, 2])
        np.testing.assert_allclose(coeff, np.poly(m)[1:], rtol=1e-12, atol=1e-12)


def test_random_tensors_match_eigvalsh() -> None:
    rng = np.random.default_rng(RNG_SEED)
    a = rng.normal(size=(2000, 3, 3)) * 10.0 ** rng.uniform(-6, 6, (2000, 1, 1))
    # eigvalsh-level accuracy: a few ulps of the largest entry (tolerance 1e-13 ≈ 500 eps)
    _check((a + a.transpose(0, 2, 1)) / 2, rtol=1e-13)


@pytest.mark.parametrize(
    "eigs",
    [
        (1.0, 1.0, 1.0),  # triple root (isotropic)
        (0.0, 0.0, 0.0),  # zero tensor
        (2.0, 2.0, -1.0),  # double root, R/Q^1.5 = +1 exactly
        (-1.0, 3.0, 3.0),  # double root, other sign
        (5.0, 0.0, -5.0),  # pure shear, R = 0
        (1e-300, 0.0, -1e-300),  # tiny scale
    ],
)
def test_degenerate_tensors(eigs: tuple[float, float, float]) -> None:
    rng = np.random.default_rng(RNG_SEED)
    ms = np.stack([_sym_from_eigs(np.array(eigs), rng) for _ in range(100)])
    _check(ms, rtol=1e-13)
    d = np.diag(eigs)
    # a diagonal tensor: exact up to the rounding of the mean shift (4 ulp of the largest entry)
    tol = 4 * np.finfo(float).eps * max(abs(e) for e in eigs)
    np.testing.assert_allclose(eigvals_sym3(d), sorted(eigs, reverse=True), rtol=0, atol=tol)


@pytest.mark.parametrize("gap", [1e-4, 1e-8, 1e-12, 1e-15])
def test_near_degenerate_tensors(gap: float) -> None:
    """Two (or three) eigenvalues a relative ``gap`` apart.

    The plain trigonometric pair next to a double root is only good to ~sqrt(eps) (arccos near
    ±1: 1e-8 relative, measured); with the deflation fix all three roots stay at eigvalsh
    accuracy, 1e-13 of the largest entry.
    """
    rng = np.random.default_rng(RNG_SEED)
    cases = []
    for _ in range(300):
        base = rng.normal()
        cases.append(_sym_from_eigs(np.array([base, base + gap, rng.normal()]), rng))
        cases.append(_sym_from_eigs(np.array([base, base + gap, base - gap]), rng))
    _check(np.stack(cases), rtol=1e-13)


def test_2d_roots_match_eigvalsh() -> None:
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(2000):
        a, b, c = rng.normal(size=3) * 10.0 ** rng.uniform(-4, 4)
        m = np.array([[a, c], [c, b]])
        got = eig_sym2(a, b, c)
        ref = np.linalg.eigvalsh(m)[::-1]
        assert abs(got[0] - ref[0]) <= 1e-13 * np.abs(m).max()
        assert abs(got[1] - ref[1]) <= 1e-13 * np.abs(m).max()
    # 2-D with an in-plane eigenvalue of exactly 0 (rank-1 tensor)
    assert eig_sym2(2.0, 0.0, 0.0) == pytest.approx((2.0, 0.0), abs=1e-15)
    assert eig_sym2(0.0, -3.0, 0.0) == pytest.approx((0.0, -3.0), abs=1e-15)


def test_eig_sym3_sorted_descending() -> None:
    l1, l2, l3 = eig_sym3(1.0, 5.0, -2.0, 0.3, 0.0, 0.0)
    assert l1 >= l2 >= l3
