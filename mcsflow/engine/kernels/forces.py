"""Force passes (parallel, each writes only its own rows) and the deterministic per-disc gather.

Sign conventions (pfc-lpbm-and-ae.md §1): n = unit vector from disc i to disc j (i < j), t = (−n_y,
n_x); the contact point is c = x_i + (R_i + g/2) n with gap g = d − R_i − R_j. Stored per pair:
the force on j (fx, fy) and the torques on i and j (ti, tj); the force on i is −(fx, fy).
History rows are double-buffered: read row ``p``, write row ``1 − p`` (a step can be redone).
"""

import math

from numba import njit, prange

from mcsflow.engine.kernels.contact_linear import linear_law, pair_kn
from mcsflow.engine.kernels.contact_pbond import pbond_mode, pbond_update
from mcsflow.engine.kernels.contact_wall import closest_on_segment


@njit(cache=True, parallel=True)
def pair_pass(D, P, K, npairs, dt, p, nchunk):
    """Linear contact law on every listed disc-disc pair."""
    d_x = D.x
    d_y = D.y
    d_vx = D.vx
    d_vy = D.vy
    d_om = D.om
    d_r = D.r
    d_mat = D.mat
    p_pi = P.pi
    p_pj = P.pj
    p_fs = P.fs
    p_fx = P.fx
    p_fy = P.fy
    p_ti = P.ti
    p_tj = P.tj
    k_emod = K.emod
    k_kratio = K.kratio
    k_fric = K.fric
    q = 1 - p
    for c in prange(nchunk):
        lo = c * npairs // nchunk
        hi = (c + 1) * npairs // nchunk
        for k in range(lo, hi):
            i = p_pi[k]
            j = p_pj[k]
            dx = d_x[j] - d_x[i]
            dy = d_y[j] - d_y[i]
            ri = d_r[i]
            rj = d_r[j]
            rs = ri + rj
            d2 = dx * dx + dy * dy
            if d2 >= rs * rs:
                p_fs[q, k] = 0.0
                p_fx[k] = 0.0
                p_fy[k] = 0.0
                p_ti[k] = 0.0
                p_tj[k] = 0.0
                continue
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
            fn, fs = linear_law(ov, kn, kn / k_kratio[cls], k_fric[cls], p_fs[p, k], vt * dt)
            p_fs[q, k] = fs
            p_fx[k] = fn * nx - fs * ny
            p_fy[k] = fn * ny + fs * nx
            p_ti[k] = -ai * fs
            p_tj[k] = -aj * fs


@njit(cache=True, parallel=True)
def wall_pass(D, W, WC, K, nwc, dt, p, nchunk):
    """Linear contact law (class 3, k_n = 2 t E*) between discs and wall segments."""
    d_x = D.x
    d_y = D.y
    d_vx = D.vx
    d_vy = D.vy
    d_om = D.om
    d_r = D.r
    w_x0 = W.x0
    w_y0 = W.y0
    w_x1 = W.x1
    w_y1 = W.y1
    w_vx = W.vx
    w_vy = W.vy
    w_active = W.active
    wc_d = WC.d
    wc_w = WC.w
    wc_fs = WC.fs
    wc_fx = WC.fx
    wc_fy = WC.fy
    wc_tq = WC.tq
    k_emod = K.emod
    k_kratio = K.kratio
    k_fric = K.fric
    q = 1 - p
    emod = k_emod[3]
    kn = 2.0 * emod
    ks = kn / k_kratio[3]
    mu = k_fric[3]
    for c in prange(nchunk):
        lo = c * nwc // nchunk
        hi = (c + 1) * nwc // nchunk
        for k in range(lo, hi):
            d = wc_d[k]
            w = wc_w[k]
            qx, qy = closest_on_segment(d_x[d], d_y[d], w_x0[w], w_y0[w], w_x1[w], w_y1[w])
            dx = d_x[d] - qx
            dy = d_y[d] - qy
            r = d_r[d]
            d2 = dx * dx + dy * dy
            if w_active[w] == 0 or d2 >= r * r or d2 == 0.0:
                wc_fs[q, k] = 0.0
                wc_fx[k] = 0.0
                wc_fy[k] = 0.0
                wc_tq[k] = 0.0
                continue
            dist = math.sqrt(d2)
            nx = dx / dist
            ny = dy / dist
            ov = r - dist
            a = r - 0.5 * ov
            vt = (d_vx[d] - w_vx[w]) * (-ny) + (d_vy[d] - w_vy[w]) * nx - a * d_om[d]
            fn, fs = linear_law(ov, kn, ks, mu, wc_fs[p, k], vt * dt)
            wc_fs[q, k] = fs
            wc_fx[k] = fn * nx - fs * ny
            wc_fy[k] = fn * ny + fs * nx
            wc_tq[k] = -a * fs


@njit(cache=True, parallel=True)
def bond_pass(D, B, nb, dt, p, nchunk, chunk_breaks):
    """Parallel-bond update of every intact bond; flags breaks in ``b_brk`` (mode, else 0).

    ``chunk_breaks[c]`` counts the breaks of chunk c. New forces go to row 1 − p; the force of a
    breaking bond is kept there (it is the reference "just before the break") until the crack
    pass removes it.
    """
    d_x = D.x
    d_y = D.y
    d_vx = D.vx
    d_vy = D.vy
    d_om = D.om
    d_r = D.r
    b_i = B.i
    b_j = B.j
    b_rbar = B.rbar
    b_kn = B.kn
    b_ks = B.ks
    b_ten = B.ten
    b_coh = B.coh
    b_tanphi = B.tanphi
    b_beta = B.beta
    b_fn = B.fn
    b_fs = B.fs
    b_m = B.m
    b_state = B.state
    b_fx = B.fx
    b_fy = B.fy
    b_ti = B.ti
    b_tj = B.tj
    b_brk = B.brk
    q = 1 - p
    for c in prange(nchunk):
        lo = c * nb // nchunk
        hi = (c + 1) * nb // nchunk
        nbrk = 0
        for b in range(lo, hi):
            if b_state[b] != 3:
                continue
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
            fn, fs, m = pbond_update(
                b_fn[p, b],
                b_fs[p, b],
                b_m[p, b],
                b_kn[b],
                b_ks[b],
                b_rbar[b],
                vn * dt,
                vt * dt,
                (d_om[j] - d_om[i]) * dt,
            )
            b_fn[q, b] = fn
            b_fs[q, b] = fs
            b_m[q, b] = m
            # force on j: -F̄_n n + F̄_s t ; torques incl. the bond moment
            b_fx[b] = -fn * nx - fs * ny
            b_fy[b] = -fn * ny + fs * nx
            b_ti[b] = -ai * fs - m
            b_tj[b] = -aj * fs + m
            mode = pbond_mode(fn, fs, m, b_rbar[b], b_ten[b], b_coh[b], b_tanphi[b], b_beta[b])
            b_brk[b] = mode
            if mode != 0:
                nbrk += 1
        chunk_breaks[c] = nbrk


@njit(cache=True, inline="always")
def _sum_disc(d, p_ptr, p_fx, p_fy, p_ti, p_in_ptr, p_in_idx, p_tj, b_adj_ptr, b_adj, b_fx, b_fy,
              b_ti, b_tj, wc_ptr, wc_fx, wc_fy, wc_tq):  # fmt: skip
    """Total contact force and torque on disc d, summed in a fixed order."""
    fx = 0.0
    fy = 0.0
    tq = 0.0
    for k in range(p_ptr[d], p_ptr[d + 1]):
        fx -= p_fx[k]
        fy -= p_fy[k]
        tq += p_ti[k]
    for a in range(p_in_ptr[d], p_in_ptr[d + 1]):
        k = p_in_idx[a]
        fx += p_fx[k]
        fy += p_fy[k]
        tq += p_tj[k]
    for a in range(b_adj_ptr[d], b_adj_ptr[d + 1]):
        b = b_adj[a]
        if b >= 0:  # d is the bond's first disc
            fx -= b_fx[b]
            fy -= b_fy[b]
            tq += b_ti[b]
        else:
            b = -1 - b
            fx += b_fx[b]
            fy += b_fy[b]
            tq += b_tj[b]
    for k in range(wc_ptr[d], wc_ptr[d + 1]):
        fx += wc_fx[k]
        fy += wc_fy[k]
        tq += wc_tq[k]
    return fx, fy, tq


@njit(cache=True, parallel=True)
def gather(D, P, WC, B, n, nchunk):
    """Sum pair, bond and wall forces per disc in a fixed order (no racing scatter).

    Bond adjacency entries are ``b`` when the disc is ``B.i[b]`` and ``-1 - b`` otherwise.
    """
    d_fx = D.fx
    d_fy = D.fy
    d_tq = D.tq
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
        for d in range(lo, hi):
            fx, fy, tq = _sum_disc(d, p_ptr, p_fx, p_fy, p_ti, p_in_ptr, p_in_idx, p_tj,
                                   b_adj_ptr, b_adj, b_fx, b_fy, b_ti, b_tj, wc_ptr, wc_fx,
                                   wc_fy, wc_tq)  # fmt: skip
            d_fx[d] = fx
            d_fy[d] = fy
            d_tq[d] = tq


@njit(cache=True, parallel=True)
def force_pass(D, W, P, WC, B, K, npairs, nwc, nb, dt, p, nchunk, chunk_breaks):
    """Pairs, wall contacts and bonds in one parallel region (one barrier per step).

    Same arithmetic as :func:`pair_pass`, :func:`wall_pass` and :func:`bond_pass`.
    """
    d_x = D.x
    d_y = D.y
    d_vx = D.vx
    d_vy = D.vy
    d_om = D.om
    d_r = D.r
    d_mat = D.mat
    p_pi = P.pi
    p_pj = P.pj
    p_fs = P.fs
    p_fx = P.fx
    p_fy = P.fy
    p_ti = P.ti
    p_tj = P.tj
    k_emod = K.emod
    k_kratio = K.kratio
    k_fric = K.fric
    q = 1 - p
    w_x0 = W.x0
    w_y0 = W.y0
    w_x1 = W.x1
    w_y1 = W.y1
    w_vx = W.vx
    w_vy = W.vy
    w_active = W.active
    wc_d = WC.d
    wc_w = WC.w
    wc_fs = WC.fs
    wc_fx = WC.fx
    wc_fy = WC.fy
    wc_tq = WC.tq
    emod = k_emod[3]
    knw = 2.0 * emod
    ksw = knw / k_kratio[3]
    muw = k_fric[3]
    b_i = B.i
    b_j = B.j
    b_rbar = B.rbar
    b_kn = B.kn
    b_ks = B.ks
    b_ten = B.ten
    b_coh = B.coh
    b_tanphi = B.tanphi
    b_beta = B.beta
    b_fn = B.fn
    b_fs = B.fs
    b_m = B.m
    b_state = B.state
    b_fx = B.fx
    b_fy = B.fy
    b_ti = B.ti
    b_tj = B.tj
    b_brk = B.brk
    for c in prange(nchunk):
        lo = c * npairs // nchunk
        hi = (c + 1) * npairs // nchunk
        for k in range(lo, hi):
            i = p_pi[k]
            j = p_pj[k]
            dx = d_x[j] - d_x[i]
            dy = d_y[j] - d_y[i]
            ri = d_r[i]
            rj = d_r[j]
            rs = ri + rj
            d2 = dx * dx + dy * dy
            if d2 >= rs * rs:
                p_fs[q, k] = 0.0
                p_fx[k] = 0.0
                p_fy[k] = 0.0
                p_ti[k] = 0.0
                p_tj[k] = 0.0
                continue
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
            fn, fs = linear_law(ov, kn, kn / k_kratio[cls], k_fric[cls], p_fs[p, k], vt * dt)
            p_fs[q, k] = fs
            p_fx[k] = fn * nx - fs * ny
            p_fy[k] = fn * ny + fs * nx
            p_ti[k] = -ai * fs
            p_tj[k] = -aj * fs
        lo = c * nwc // nchunk
        hi = (c + 1) * nwc // nchunk
        for k in range(lo, hi):
            wd = wc_d[k]
            w = wc_w[k]
            qx, qy = closest_on_segment(d_x[wd], d_y[wd], w_x0[w], w_y0[w], w_x1[w], w_y1[w])
            dx = d_x[wd] - qx
            dy = d_y[wd] - qy
            r = d_r[wd]
            d2 = dx * dx + dy * dy
            if w_active[w] == 0 or d2 >= r * r or d2 == 0.0:
                wc_fs[q, k] = 0.0
                wc_fx[k] = 0.0
                wc_fy[k] = 0.0
                wc_tq[k] = 0.0
                continue
            dist = math.sqrt(d2)
            nx = dx / dist
            ny = dy / dist
            ov = r - dist
            a = r - 0.5 * ov
            vt = (d_vx[wd] - w_vx[w]) * (-ny) + (d_vy[wd] - w_vy[w]) * nx - a * d_om[wd]
            fn, fs = linear_law(ov, knw, ksw, muw, wc_fs[p, k], vt * dt)
            wc_fs[q, k] = fs
            wc_fx[k] = fn * nx - fs * ny
            wc_fy[k] = fn * ny + fs * nx
            wc_tq[k] = -a * fs
        lo = c * nb // nchunk
        hi = (c + 1) * nb // nchunk
        nbrk = 0
        for b in range(lo, hi):
            if b_state[b] != 3:
                continue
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
            fn, fs, m = pbond_update(
                b_fn[p, b],
                b_fs[p, b],
                b_m[p, b],
                b_kn[b],
                b_ks[b],
                b_rbar[b],
                vn * dt,
                vt * dt,
                (d_om[j] - d_om[i]) * dt,
            )
            b_fn[q, b] = fn
            b_fs[q, b] = fs
            b_m[q, b] = m
            # force on j: -F̄_n n + F̄_s t ; torques incl. the bond moment
            b_fx[b] = -fn * nx - fs * ny
            b_fy[b] = -fn * ny + fs * nx
            b_ti[b] = -ai * fs - m
            b_tj[b] = -aj * fs + m
            mode = pbond_mode(fn, fs, m, b_rbar[b], b_ten[b], b_coh[b], b_tanphi[b], b_beta[b])
            b_brk[b] = mode
            if mode != 0:
                nbrk += 1
        chunk_breaks[c] = nbrk
