"""Linear frictional contact (no tension, Coulomb slip), pfc-lpbm-and-ae.md §1 "linear part".

k_n = A E* / L with A = 2 min(R1, R2) t, L = R1 + R2 (t = 1 m); k_s = k_n / κ*.
F_n = k_n · overlap (≥ 0), F_s ← F_s − k_s Δδ_s capped at μ F_n.
"""

import math

from numba import njit


@njit(cache=True, inline="always")
def pair_kn(r1: float, r2: float, emod: float) -> float:
    """Disc-disc linear normal stiffness k_n = 2 min(R1, R2) E* / (R1 + R2) [N/m]."""
    return 2.0 * min(r1, r2) * emod / (r1 + r2)


@njit(cache=True, inline="always")
def linear_law(overlap: float, kn: float, ks: float, mu: float, fs_old: float, dds: float):
    """Return (F_n, F_s) [N]: normal force (compression +) and the slipped shear force."""
    fn = kn * overlap
    fs = fs_old - ks * dds
    cap = mu * fn
    if math.fabs(fs) > cap:
        fs = math.copysign(cap, fs)
    return fn, fs
