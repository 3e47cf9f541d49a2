"""Closed-form eigenvalues of a symmetric moment tensor (paper eqs 19-20, with the fixes).

The characteristic cubic of a 3×3 tensor M is λ³ + aλ² + bλ + c = 0 with (eq 20)

    a = -(M11 + M22 + M33)
    b = M11 M22 + M22 M33 + M33 M11 - M12 M21 - M23 M32 - M31 M13   (sum of principal 2×2 minors)
    c = -det M

and its three real roots (symmetric M) follow from the trigonometric solution (eq 19)

    Q = (a² - 3b)/9,  R = (2a³ - 9ab + 27c)/54,  θ = arccos(R / Q^{3/2}),
    m_1 = -2√Q cos(θ/3) - a/3,  m_2 = -2√Q cos((θ + 2π)/3) - a/3,  m_3 = -2√Q cos((θ - 2π)/3) - a/3.

Fixes (``docs/ae.md``, ``paper-equations.md`` section 4):

* θ uses ``arccos`` with its argument clipped to [-1, 1] (the printed ``arctan`` form is wrong for
  R < 0, and rounding can push |R| / Q^{3/2} just past 1);
* b is the sum of the principal minors (the printed product is a typo);
* the roots are computed after shifting M by its mean eigenvalue tr(M)/3.  The shifted tensor has
  a = 0, Q = tr(D²)/6 (a sum of squares, never negative, no cancellation) and R = det(D)/2, so
  eq 19 is evaluated exactly as printed but without the catastrophic cancellation of a² - 3b for
  near-isotropic tensors; the roots are shifted back by tr(M)/3.  Mathematically identical.
* the tensor is first scaled by its largest entry; Q ≤ 1e-60 after scaling is a triple root
  (all three eigenvalues tr(M)/3);
* next to a double root the trigonometric pair loses half its digits (arccos near ±1), so that
  pair is recomputed by deflation with the isolated root (see :func:`eig_sym3`);
* in 2-D (M33 = 0, c = 0) the cubic factors exactly into λ and a quadratic (:func:`eig_sym2`).

Only the symmetric part of M enters; in 2-D, M13 = M23 = M33 = 0 and one root is 0.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

_TWO_PI_3 = 2.0 * math.pi / 3.0


@njit(cache=True)
def cubic_coefficients(
    m11: float, m22: float, m33: float, m12: float, m23: float, m13: float
) -> tuple[float, float, float]:
    """Eq 20 for a symmetric tensor: (a, b, c) of λ³ + aλ² + bλ + c = 0."""
    a = -(m11 + m22 + m33)
    b = m11 * m22 + m22 * m33 + m33 * m11 - m12 * m12 - m23 * m23 - m13 * m13
    det = (
        m11 * (m22 * m33 - m23 * m23)
        - m12 * (m12 * m33 - m23 * m13)
        + m13 * (m12 * m23 - m22 * m13)
    )
    return a, b, -det


@njit(cache=True)
def _quadratic_pair(p: float, r: float, q: float) -> tuple[float, float]:
    """Roots (larger, smaller) of λ² - (p + r)λ + (pr - q²) = 0, i.e. of [[p, q], [q, r]].

    The discriminant (p + r)² - 4(pr - q²) is written as the sum of squares (p - r)² + 4q², so
    close roots lose no digits.
    """
    half = 0.5 * (p + r)
    rad = math.hypot(0.5 * (p - r), q)
    return half + rad, half - rad


@njit(cache=True)
def eig_sym3(
    m11: float, m22: float, m33: float, m12: float, m23: float, m13: float
) -> tuple[float, float, float]:
    """Eigenvalues of a symmetric 3×3 tensor by eqs 19-20, sorted m_1 ≥ m_2 ≥ m_3.

    Units follow the input (N·m for a moment tensor).  The trigonometric roots of eq 19 are
    exact for the isolated root, but the pair next to a double root (θ near 0 or π) carries an
    error of order sqrt(eps)·sqrt(Q).  The pair is therefore recomputed by deflation: the
    eigenvector of the isolated root (a cross product of two rows of D - m I), the 2×2
    restriction of D to its orthogonal plane, and the quadratic of :func:`_quadratic_pair`.
    """
    # normalise by the largest entry (no under/overflow in Q³ for any input scale)
    sc = max(abs(m11), abs(m22), abs(m33), abs(m12), abs(m23), abs(m13))
    if sc == 0.0 or not math.isfinite(sc):
        return m11 + 0.0 * sc, m22 + 0.0 * sc, m33 + 0.0 * sc
    n11, n22, n33, n12, n23, n13 = m11 / sc, m22 / sc, m33 / sc, m12 / sc, m23 / sc, m13 / sc
    l1, l2, l3 = _eig_sym3_unit(n11, n22, n33, n12, n23, n13)
    return l1 * sc, l2 * sc, l3 * sc


@njit(cache=True)
def _eig_sym3_unit(
    m11: float, m22: float, m33: float, m12: float, m23: float, m13: float
) -> tuple[float, float, float]:
    """:func:`eig_sym3` for a tensor whose largest entry is 1 in magnitude."""
    mean = (m11 + m22 + m33) / 3.0
    d11 = m11 - mean
    d22 = m22 - mean
    d33 = m33 - mean
    # eq 20 on the shifted tensor D: a = 0, so Q = -b/3 and R = 27c/54 = c/2
    a, b, c = cubic_coefficients(d11, d22, d33, m12, m23, m13)
    q = (d11 * d11 + d22 * d22 + d33 * d33 + 2.0 * (m12 * m12 + m23 * m23 + m13 * m13)) / 6.0
    if q <= 1e-60:
        return mean, mean, mean
    r = (2.0 * a * a * a - 9.0 * a * b + 27.0 * c) / 54.0
    arg = r / (q * math.sqrt(q))
    arg = min(1.0, max(-1.0, arg))
    theta = math.acos(arg)
    sq = 2.0 * math.sqrt(q)
    # eq 19 (a/3 of the shifted cubic is 0; the mean is added back at the end)
    x_small = -sq * math.cos(theta / 3.0)
    x_large = -sq * math.cos(theta / 3.0 + _TWO_PI_3)
    x_mid = -sq * math.cos(theta / 3.0 - _TWO_PI_3)
    iso = x_small if arg >= 0.0 else x_large  # the root away from the (near-)double pair
    # eigenvector of the isolated root: largest cross product of rows of D - iso I
    a1, a2, a3 = d11 - iso, m12, m13
    b1, b2, b3 = m12, d22 - iso, m23
    c1, c2, c3 = m13, m23, d33 - iso
    v1, v2, v3 = a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1
    n = v1 * v1 + v2 * v2 + v3 * v3
    w1, w2, w3 = a2 * c3 - a3 * c2, a3 * c1 - a1 * c3, a1 * c2 - a2 * c1
    nw = w1 * w1 + w2 * w2 + w3 * w3
    if nw > n:
        v1, v2, v3, n = w1, w2, w3, nw
    w1, w2, w3 = b2 * c3 - b3 * c2, b3 * c1 - b1 * c3, b1 * c2 - b2 * c1
    nw = w1 * w1 + w2 * w2 + w3 * w3
    if nw > n:
        v1, v2, v3, n = w1, w2, w3, nw
    if not n > 0.0:
        lo, hi = x_small, x_large
        return hi + mean, x_mid + mean, lo + mean
    n = math.sqrt(n)
    v1, v2, v3 = v1 / n, v2 / n, v3 / n
    # orthonormal u, w spanning the plane orthogonal to v
    if abs(v1) <= abs(v2) and abs(v1) <= abs(v3):
        u1, u2, u3 = 0.0, v3, -v2
    elif abs(v2) <= abs(v3):
        u1, u2, u3 = -v3, 0.0, v1
    else:
        u1, u2, u3 = v2, -v1, 0.0
    nu = math.sqrt(u1 * u1 + u2 * u2 + u3 * u3)
    u1, u2, u3 = u1 / nu, u2 / nu, u3 / nu
    w1, w2, w3 = v2 * u3 - v3 * u2, v3 * u1 - v1 * u3, v1 * u2 - v2 * u1
    du1 = d11 * u1 + m12 * u2 + m13 * u3
    du2 = m12 * u1 + d22 * u2 + m23 * u3
    du3 = m13 * u1 + m23 * u2 + d33 * u3
    dw1 = d11 * w1 + m12 * w2 + m13 * w3
    dw2 = m12 * w1 + d22 * w2 + m23 * w3
    dw3 = m13 * w1 + m23 * w2 + d33 * w3
    p = u1 * du1 + u2 * du2 + u3 * du3
    s = w1 * dw1 + w2 * dw2 + w3 * dw3
    t = u1 * dw1 + u2 * dw2 + u3 * dw3
    y1, y2 = _quadratic_pair(p, s, t)
    # sort the three roots descending
    l1, l2, l3 = iso, y1, y2
    if l1 < l2:
        l1, l2 = l2, l1
    if l2 < l3:
        l2, l3 = l3, l2
    if l1 < l2:
        l1, l2 = l2, l1
    return l1 + mean, l2 + mean, l3 + mean


@njit(cache=True)
def eig_sym2(mxx: float, myy: float, mxy_sym: float) -> tuple[float, float]:
    """In-plane eigenvalues (m_1 ≥ m_2) of a symmetric 2-D tensor: eqs 19-20 with M33 = 0.

    In 2-D, M13 = M23 = M33 = 0, so c = 0 in eq 20 and the cubic factors as
    λ (λ² + aλ + b) = 0: one root is exactly 0 (the out-of-plane axis) and the in-plane pair is
    (-a ± sqrt(a² - 4b)) / 2 with a² - 4b = (M11 - M22)² + 4 M12² (a sum of squares, so the
    pair is accurate even when it is (nearly) equal).  ``mxy_sym`` = (M12 + M21) / 2.
    """
    return _quadratic_pair(mxx, myy, mxy_sym)


def eigvals_sym3(m: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Closed-form eigenvalues of symmetric tensors, shape (..., 3, 3) -> (..., 3), descending.

    Uses the upper triangle; a convenience wrapper over :func:`eig_sym3` for tests and users.
    """
    arr = np.asarray(m, dtype=np.float64)
    flat = arr.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 3))
    for k in range(flat.shape[0]):
        t = flat[k]
        out[k] = eig_sym3(t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[1, 2], t[0, 2])
    return out.reshape((*arr.shape[:-2], 3))
