"""Law of motion: PFC centred-difference (leapfrog / velocity Verlet) update with local damping.

Per degree of freedom: F_d = F (1 − α sign(F · v)) with v at t − Δt/2, then
v(t + Δt/2) = v(t − Δt/2) + F_d / m Δt and x(t + Δt) = x(t) + v(t + Δt/2) Δt.
Clumps gather force and torque from their member discs (about the clump centre), integrate as one
rigid body and place their members back (x_d = X + R(θ) d, v_d = V + ω × (x_d − X)).
"""

import math

from numba import njit, prange

from mcsflow.engine.kernels.forces import _sum_disc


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


@njit(cache=True, parallel=True)
def move_discs(D, P, WC, B, n, dt, alpha, gx, gy, vmax, nchunk, bad, disp):
    """Gather the forces of the last step per disc, then advance the free discs (clump < 0).

    ``bad[c]`` = first runaway disc of chunk c or -1; ``disp[c]`` = largest squared
    displacement since the last neighbour rebuild in chunk c [m²].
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
    p_ptr = P.ptr
    p_fx = P.fx
    p_fy = P.fy
    p_ti = P.ti
    p_tj = P.tj
    p_in_ptr = P.in_ptr
    p_in_idx = P.in_idx
    wc_ptr = WC.ptr
    wc_fx = WC.fx
    wc_fy = WC.fy
    wc_tq = WC.tq
    b_fx = B.fx
    b_fy = B.fy
    b_ti = B.ti
    b_tj = B.tj
    b_adj_ptr = B.adj_ptr
    b_adj = B.adj
    for c in prange(nchunk):
        lo = c * n // nchunk
        hi = (c + 1) * n // nchunk
        b = -1
        dmax = 0.0
        for i in range(lo, hi):
            fxc, fyc, tqc = _sum_disc(i, p_ptr, p_fx, p_fy, p_ti, p_in_ptr, p_in_idx, p_tj,
                                      b_adj_ptr, b_adj, b_fx, b_fy, b_ti, b_tj, wc_ptr, wc_fx,
                                      wc_fy, wc_tq)  # fmt: skip
            d_fx[i] = fxc
            d_fy[i] = fyc
            d_tq[i] = tqc
            if d_clump[i] >= 0:
                continue
            m = d_m[i]
            fx = _damp(fxc + m * gx, d_vx[i], alpha)
            fy = _damp(fyc + m * gy, d_vy[i], alpha)
            tq = _damp(tqc, d_om[i], alpha)
            vx = d_vx[i] + fx / m * dt
            vy = d_vy[i] + fy / m * dt
            om = d_om[i] + tq / d_inertia[i] * dt
            d_vx[i] = vx
            d_vy[i] = vy
            d_om[i] = om
            x = d_x[i] + vx * dt
            y = d_y[i] + vy * dt
            d_x[i] = x
            d_y[i] = y
            d_th[i] += om * dt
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
    nc = c_x.shape[0]
    for k in prange(nc):
        fx = c_m[k] * gx
        fy = c_m[k] * gy
        tq = 0.0
        X = c_x[k]
        Y = c_y[k]
        for q in range(c_ptr[k], c_ptr[k + 1]):
            d = c_mem[q]
            fx += d_fx[d]
            fy += d_fy[d]
            tq += d_tq[d] + (d_x[d] - X) * d_fy[d] - (d_y[d] - Y) * d_fx[d]
        fx = _damp(fx, c_vx[k], alpha)
        fy = _damp(fy, c_vy[k], alpha)
        tq = _damp(tq, c_om[k], alpha)
        vx = c_vx[k] + fx / c_m[k] * dt
        vy = c_vy[k] + fy / c_m[k] * dt
        om = c_om[k] + tq / c_inertia[k] * dt
        c_vx[k] = vx
        c_vy[k] = vy
        c_om[k] = om
        X += vx * dt
        Y += vy * dt
        th = c_th[k] + om * dt
        c_x[k] = X
        c_y[k] = Y
        c_th[k] = th
        cs = math.cos(th)
        sn = math.sin(th)
        b = -1
        dmax = 0.0
        for q in range(c_ptr[k], c_ptr[k + 1]):
            d = c_mem[q]
            rx = cs * c_dx[q] - sn * c_dy[q]
            ry = sn * c_dx[q] + cs * c_dy[q]
            d_x[d] = X + rx
            d_y[d] = Y + ry
            ex = d_x[d] - d_xref[d]
            ey = d_y[d] - d_yref[d]
            dmax = max(dmax, ex * ex + ey * ey)
            d_vx[d] = vx - om * ry
            d_vy[d] = vy + om * rx
            d_om[d] = om
            d_th[d] = th
            if b < 0 and _bad(d_vx[d], d_vy[d], om, vmax):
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
