"""Linear parallel bond (PFC linearpbond), pfc-lpbm-and-ae.md §1 "parallel bond".

Section: Ā = 2 R̄ t, Ī = (2/3) R̄³ t (t = 1 m). Increments (tension +):
F̄_n += k̄_n Ā Δδ_n, F̄_s −= k̄_s Ā Δδ_s, M̄ −= k̄_n Ī Δθ.
Stresses σ̄ = F̄_n/Ā + β̄|M̄|R̄/Ī, τ̄ = |F̄_s|/Ā. Tension break (mode 1) if σ̄ ≥ pb_ten, checked
first; else shear break (mode 2) if τ̄ ≥ pb_coh − min(F̄_n/Ā, pb_ten)·tan φ̄.
"""

import math

from numba import njit


@njit(cache=True, inline="always")
def pbond_update(
    fn: float,
    fs: float,
    m: float,
    kn: float,
    ks: float,
    rbar: float,
    ddn: float,
    dds: float,
    dth: float,
):
    """Incremental force/moment update; returns (F̄_n, F̄_s, M̄) in N, N, N m."""
    area = 2.0 * rbar
    inert = (2.0 / 3.0) * rbar * rbar * rbar
    return fn + kn * area * ddn, fs - ks * area * dds, m - kn * inert * dth


@njit(cache=True, inline="always")
def pbond_mode(
    fn: float,
    fs: float,
    m: float,
    rbar: float,
    ten: float,
    coh: float,
    tanphi: float,
    beta: float,
) -> int:
    """Failure check: 0 intact, 1 tension, 2 shear (capped Mohr-Coulomb strength)."""
    area = 2.0 * rbar
    inert = (2.0 / 3.0) * rbar * rbar * rbar
    sig_n = fn / area
    sigma = sig_n + beta * math.fabs(m) * rbar / inert
    if sigma >= ten:
        return 1
    tau = math.fabs(fs) / area
    tau_c = coh - min(sig_n, ten) * tanphi
    if tau >= tau_c:
        return 2
    return 0
