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


@njit(cache=True, inline="always")
def pbond_pair(b, dt, b_i, b_j, b_rbar, b_kn, b_ks, b_ten, b_coh, b_fset, f_tanphi, f_beta, b_h,
               d_x, d_y, d_vx, d_vy, d_om, d_r):  # fmt: skip
    """Parallel-bond step of bond b (bond arrays ``b_*``, disc arrays ``d_*``).

    tan φ̄ and β̄ come from the table row ``b_fset[b]`` (``f_tanphi``, ``f_beta``: one row per
    distinct pair of values, a handful per model).

    Reads the history ``b_h[b]`` (F̄_n, F̄_s, M̄; shape (nb, 3)) and the relative motion of its
    discs i < j over Δt (n from i to j, t = (−n_y, n_x), lever arms a = R + g/2 with gap g). Returns
    (F̄_n, F̄_s, M̄, fx, fy, t_i, t_j, mode): the new force and moment [N, N, N m], the force on j
    [N] (−F̄_n n + F̄_s t; the force on i is its negative), the torques on i and j incl. the
    bond moment [N m], and the failure mode of :func:`pbond_mode` (0 intact).
    """
    i = b_i[b]
    j = b_j[b]
    dx = d_x[j] - d_x[i]
    dy = d_y[j] - d_y[i]
    d = math.sqrt(dx * dx + dy * dy)
    nx = dx / d
    ny = dy / d
    ri = d_r[i]
    rj = d_r[j]
    g = d - ri - rj
    ai = ri + 0.5 * g
    aj = rj + 0.5 * g
    dvx = d_vx[j] - d_vx[i]
    dvy = d_vy[j] - d_vy[i]
    vn = dvx * nx + dvy * ny
    vt = -dvx * ny + dvy * nx - d_om[j] * aj - d_om[i] * ai
    rbar = b_rbar[b]
    fn, fs, m = pbond_update(b_h[b, 0], b_h[b, 1], b_h[b, 2], b_kn[b], b_ks[b], rbar, vn * dt,
                             vt * dt, (d_om[j] - d_om[i]) * dt)  # fmt: skip
    k = b_fset[b]
    mode = pbond_mode(fn, fs, m, rbar, b_ten[b], b_coh[b], f_tanphi[k], f_beta[k])
    return fn, fs, m, -fn * nx - fs * ny, -fn * ny + fs * nx, -ai * fs - m, -aj * fs + m, mode
