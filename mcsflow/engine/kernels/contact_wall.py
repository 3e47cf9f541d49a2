"""Disc-wall contact: nearest point of a segment, then the linear law (Table 2 ``wall`` row).

k_n = 2 t E*_wall (t = 1 m), k_s = k_n / κ*_wall; the shear history is a scalar in the contact
frame, as for disc-disc contacts (:mod:`contact_linear`).
"""

import math

from numba import njit

from mcsflow.engine.kernels.contact_linear import linear_law


@njit(cache=True, inline="always")
def closest_on_segment(px: float, py: float, x0: float, y0: float, x1: float, y1: float):
    """Nearest point (qx, qy) [m] of the segment (x0, y0)-(x1, y1) to the point (px, py)."""
    ex = x1 - x0
    ey = y1 - y0
    ll = ex * ex + ey * ey
    s = ((px - x0) * ex + (py - y0) * ey) / ll
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    return x0 + s * ex, y0 + s * ey


@njit(cache=True, inline="always")
def linear_wall(d, w, fs_old, dt, kn, ks, mu, d_x, d_y, d_vx, d_vy, d_om, d_r, w_x0, w_y0, w_x1,
                w_y1, w_vx, w_vy, w_active):  # fmt: skip
    """Linear contact of disc d with wall w (disc arrays ``d_*``, wall arrays ``w_*``).

    n = unit vector from the wall's nearest point to the disc centre; lever arm a = R −
    overlap/2; the wall moves with its prescribed velocity. Returns (F_s, fx, fy, torque): the
    new shear force [N], the force on the disc [N] and the torque on it [N m]; all zero when
    apart or the wall is inactive.
    """
    qx, qy = closest_on_segment(d_x[d], d_y[d], w_x0[w], w_y0[w], w_x1[w], w_y1[w])
    dx = d_x[d] - qx
    dy = d_y[d] - qy
    r = d_r[d]
    d2 = dx * dx + dy * dy
    if w_active[w] == 0 or d2 >= r * r or d2 == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    dist = math.sqrt(d2)
    nx = dx / dist
    ny = dy / dist
    ov = r - dist
    a = r - 0.5 * ov
    vt = (d_vx[d] - w_vx[w]) * (-ny) + (d_vy[d] - w_vy[w]) * nx - a * d_om[d]
    fn, fs = linear_law(ov, kn, ks, mu, fs_old, vt * dt)
    return fs, fn * nx - fs * ny, fn * ny + fs * nx, -a * fs
