"""Scalar moment, moment magnitude, source type and energy magnitude (paper eqs 18 and 21).

All moments are in N·m per metre of thickness (2-D, t = 1 m); energies in J per metre.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

#: Gutenberg-Richter energy-magnitude relation log10 E[J] = 1.5 M + 4.8 (Gutenberg & Richter 1956,
#: log10 E[erg] = 1.5 M + 11.8); applied to the bond strain energy released, not a radiated energy
ENERGY_MAG_SLOPE = 1.5
ENERGY_MAG_OFFSET = 4.8


@njit(cache=True)
def scalar_moment(m1: float, m2: float, m3: float) -> float:
    """Eq 18: M0 = sqrt((m1² + m2² + m3²) / 2) from the eigenvalues [N·m]."""
    return math.sqrt((m1 * m1 + m2 * m2 + m3 * m3) / 2.0)


@njit(cache=True)
def source_type_2d(m1: float, m2: float) -> float:
    """Isotropic share R in percent from the in-plane eigenvalues (2-D form).

    R = 100 tr(M) / (|tr(M)| + Σ |m_i - tr(M)/2|).  Reference values: +100 isotropic opening
    (m, m); +50 uniaxial tensile dipole (m, 0), the tensor of one bond opening along its normal;
    0 double couple (m, -m); -50 uniaxial closing (0, -m); -100 isotropic closing (-m, -m).
    A tensile crack in an elastic solid, (λ + 2μ, λ), gives 100 (λ + μ) / (λ + 2μ).
    0 for a zero tensor.
    """
    tr = m1 + m2
    den = abs(tr) + abs(m1 - tr / 2.0) + abs(m2 - tr / 2.0)
    if den == 0.0:
        return 0.0
    return 100.0 * tr / den


def moment_magnitude(m0: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Eq 21: Mw = (2/3) log10 M0 - 6 (M0 in N·m); NaN where M0 ≤ 0 or not finite."""
    m = np.asarray(m0, dtype=np.float64)
    out = np.full(m.shape, np.nan)
    ok = np.isfinite(m) & (m > 0.0)
    out[ok] = (2.0 / 3.0) * np.log10(m[ok]) - 6.0
    return out


def energy_magnitude(energy: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Energy magnitude Me = (log10 E - 4.8) / 1.5 (E in J); NaN where E ≤ 0 or unknown."""
    e = np.asarray(energy, dtype=np.float64)
    out = np.full(e.shape, np.nan)
    ok = np.isfinite(e) & (e > 0.0)
    out[ok] = (np.log10(e[ok]) - ENERGY_MAG_OFFSET) / ENERGY_MAG_SLOPE
    return out
