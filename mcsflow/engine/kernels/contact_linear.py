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


@njit(cache=True, inline="always")
def pair_apart(i, j, d_x, d_y, d_r) -> bool:
    """True when discs i and j do not touch: |x_j − x_i| ≥ R_i + R_j (the test of linear_pair)."""
    dx = d_x[j] - d_x[i]
    dy = d_y[j] - d_y[i]
    rs = d_r[i] + d_r[j]
    return dx * dx + dy * dy >= rs * rs


@njit(cache=True, inline="always")
def linear_pair(i, j, fs_old, dt, d_x, d_y, d_vx, d_vy, d_om, d_r, d_mat, k_emod, k_kratio,
                k_fric):  # fmt: skip
    """Linear contact between discs i < j (disc arrays ``d_*``, class arrays ``k_*``).

    n = unit vector from i to j, t = (−n_y, n_x); lever arms a = R − overlap/2; the class is
    mat_i + mat_j. ``fs_old`` is the shear force of the last step [N], Δδ_s = v_t Δt [m].
    Returns (F_s, fx, fy, t_i, t_j): the new shear force [N], the force on j [N] (the force on
    i is its negative) and the torques on i and j [N m]; all zero when the discs are apart.
    """
    dx = d_x[j] - d_x[i]
    dy = d_y[j] - d_y[i]
    ri = d_r[i]
    rj = d_r[j]
    rs = ri + rj
    d2 = dx * dx + dy * dy
    if d2 >= rs * rs:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    d = math.sqrt(d2)
    nx = dx / d
    ny = dy / d
    ov = rs - d
    ai = ri - 0.5 * ov
    aj = rj - 0.5 * ov
    vt = (d_vx[j] - d_vx[i]) * (-ny) + (d_vy[j] - d_vy[i]) * nx
    vt -= d_om[j] * aj + d_om[i] * ai
    cls = d_mat[i] + d_mat[j]
    kn = pair_kn(ri, rj, k_emod[cls])
    fn, fs = linear_law(ov, kn, kn / k_kratio[cls], k_fric[cls], fs_old, vt * dt)
    return fs, fn * nx - fs * ny, fn * ny + fs * nx, -ai * fs, -aj * fs
