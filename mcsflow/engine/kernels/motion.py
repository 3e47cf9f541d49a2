"""Law of motion: PFC centred-difference (leapfrog / velocity Verlet) update with local damping.

Per degree of freedom: F_d = F (1 − α sign(F · v)) with v at t − Δt/2, then
v(t + Δt/2) = v(t − Δt/2) + F_d / m Δt and x(t + Δt) = x(t) + v(t + Δt/2) Δt.
Clumps gather force and torque from their member discs (about the clump centre), integrate as one
rigid body and place their members back (x_d = X + R(θ) d, v_d = V + ω × (x_d − X)).
"""

import math

from numba import njit, prange

from mcsflow.engine.kernels.forces import gather_rows


@njit(cache=True, inline="always")
def _damp(f: float, v: float, alpha: float) -> float:
    fv = f * v
    if fv > 0.0:
        return f * (1.0 - alpha)
    if fv < 0.0:
        return f * (1.0 + alpha)
    return f


@njit(cache=True, inline="always")
def _bad(vx: float, vy: float, om: float, vmax: float) -> bool:
    v2 = vx * vx + vy * vy
    return not (v2 <= vmax * vmax) or not math.isfinite(om)


@njit(cache=True, inline="always")
def _advance(k, fx, fy, tq, m, inertia, alpha, dt, x, y, th, vx, vy, om):
    """One damped centred-difference step of rigid body k (a disc or a clump), in place.

    (fx, fy, tq): total force [N] (gravity included) and torque [N m]; m [kg], inertia [kg m²];
    the arrays x, y, th (at t → t + Δt) and vx, vy, om (at t − Δt/2 → t + Δt/2) are updated at
    row k; returns the new (x, y, θ, vx, vy, ω).
    """
    vxk = vx[k] + _damp(fx, vx[k], alpha) / m * dt
    vyk = vy[k] + _damp(fy, vy[k], alpha) / m * dt
    omk = om[k] + _damp(tq, om[k], alpha) / inertia * dt
    vx[k] = vxk
    vy[k] = vyk
    om[k] = omk
    xk = x[k] + vxk * dt
    yk = y[k] + vyk * dt
    thk = th[k] + omk * dt
    x[k] = xk
    y[k] = yk
    th[k] = thk
    return xk, yk, thk, vxk, vyk, omk


@njit(cache=True, parallel=True)
def move_discs(D, P, WC, B, n, dt, alpha, gx, gy, vmax, nchunk, bad, disp):
    """Gather the forces of the last step per disc, then advance the free discs (clump < 0).

    ``bad[c]`` = first runaway disc of chunk c or -1; ``disp[c]`` = largest squared
    displacement since the last neighbour rebuild in chunk c [m²]. The arrays are taken out of
    the bundle first (see ``forces``: namedtuple fields in a prange body).
    """
    d_x = D.x
    d_y = D.y
    d_th = D.th
    d_vx = D.vx
    d_vy = D.vy
    d_om = D.om
    d_m = D.m
    d_inertia = D.inertia
    d_clump = D.clump
    d_fx = D.fx
    d_fy = D.fy
    d_tq = D.tq
    d_xref = D.xref
    d_yref = D.yref
    for c in prange(nchunk):
        lo = c * n // nchunk
        hi = (c + 1) * n // nchunk
        gather_rows(lo, hi, P, WC, B, d_fx, d_fy, d_tq)
        b = -1
        dmax = 0.0
        for i in range(lo, hi):
            if d_clump[i] >= 0:
                continue
            m = d_m[i]
            x, y, _, vx, vy, om = _advance(i, d_fx[i] + m * gx, d_fy[i] + m * gy, d_tq[i], m,
                                           d_inertia[i], alpha, dt, d_x, d_y, d_th, d_vx, d_vy,
                                           d_om)  # fmt: skip
            ex = x - d_xref[i]
            ey = y - d_yref[i]
            dmax = max(dmax, ex * ex + ey * ey)
            if b < 0 and _bad(vx, vy, om, vmax):
                b = i
        bad[c] = b
        disp[c] = dmax


@njit(cache=True, parallel=True)
def move_clumps(D, C, dt, alpha, gx, gy, vmax, bad, disp):
    """Advance rigid clumps one step and place their members; ``bad[k]`` member disc or -1.

    Reads the member forces gathered by :func:`move_discs`; ``disp[k]`` is the largest squared
    member displacement since the last rebuild [m²].
    """
    d_xref = D.xref
    d_yref = D.yref
    d_x = D.x
    d_y = D.y
    d_th = D.th
    d_vx = D.vx
    d_vy = D.vy
    d_om = D.om
    d_fx = D.fx
    d_fy = D.fy
    d_tq = D.tq
    c_x = C.x
    c_y = C.y
    c_th = C.th
    c_vx = C.vx
    c_vy = C.vy
    c_om = C.om
    c_m = C.m
    c_inertia = C.inertia
    c_ptr = C.ptr
    c_mem = C.mem
    c_dx = C.dx
    c_dy = C.dy
    for k in prange(c_x.shape[0]):
        fx = c_m[k] * gx
        fy = c_m[k] * gy
        tq = 0.0
        for q in range(c_ptr[k], c_ptr[k + 1]):
            d = c_mem[q]
            fx += d_fx[d]
            fy += d_fy[d]
            tq += d_tq[d] + (d_x[d] - c_x[k]) * d_fy[d] - (d_y[d] - c_y[k]) * d_fx[d]
        X, Y, th, vx, vy, om = _advance(k, fx, fy, tq, c_m[k], c_inertia[k], alpha, dt, c_x, c_y,
                                        c_th, c_vx, c_vy, c_om)  # fmt: skip
        cs = math.cos(th)
        sn = math.sin(th)
        b = -1
        dmax = 0.0
        for q in range(c_ptr[k], c_ptr[k + 1]):
            d = c_mem[q]
            rx = cs * c_dx[q] - sn * c_dy[q]
            ry = sn * c_dx[q] + cs * c_dy[q]
            x = X + rx
            y = Y + ry
            d_x[d] = x
            d_y[d] = y
            ex = x - d_xref[d]
            ey = y - d_yref[d]
            dmax = max(dmax, ex * ex + ey * ey)
            dvx = vx - om * ry
            dvy = vy + om * rx
            d_vx[d] = dvx
            d_vy[d] = dvy
            d_om[d] = om
            d_th[d] = th
            if b < 0 and _bad(dvx, dvy, om, vmax):
                b = d
        bad[k] = b
        disp[k] = dmax


@njit(cache=True)
def move_walls(W, dt):
    """Translate every wall by its prescribed velocity times Δt."""
    for w in range(W.x0.shape[0]):
        W.x0[w] += W.vx[w] * dt
        W.x1[w] += W.vx[w] * dt
        W.y0[w] += W.vy[w] * dt
        W.y1[w] += W.vy[w] * dt


@njit(cache=True)
def first_bad(bad):
    """Smallest flagged index in ``bad`` (or -1)."""
    out = -1
    for c in range(bad.shape[0]):
        if bad[c] >= 0 and (out < 0 or bad[c] < out):
            out = bad[c]
    return out
