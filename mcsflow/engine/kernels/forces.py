"""The force pass (parallel, each item writes only its own rows) and the per-disc gather.

Sign conventions (pfc-lpbm-and-ae.md §1): n = unit vector from disc i to disc j (i < j), t = (−n_y,
n_x); the contact point is c = x_i + (R_i + g/2) n with gap g = d − R_i − R_j. Stored per pair:
the force on j (fx, fy) and the torques on i and j (ti, tj); the force on i is −(fx, fy).
Contact history rows are double-buffered: read row ``p``, write row ``1 − p``; the bond history is
updated in place (a step stopped after its force pass resumes after it, ``kernels.step``).
The laws are in ``contact_linear`` (pairs), ``contact_wall`` (disc-wall) and ``contact_pbond``
(parallel bonds); the loops here only iterate over the rows and store the results.

Parallel kernels take the arrays out of their bundles before the loops: inside a prange body a
write through a namedtuple field is lost (numba issues #5872, #7135), and a read through one is
reloaded on every iteration (measured 12-24 % slower here).
"""

from numba import njit, prange

from mcsflow.engine.kernels.contact_linear import linear_pair, pair_apart
from mcsflow.engine.kernels.contact_pbond import pbond_pair
from mcsflow.engine.kernels.contact_wall import linear_wall


@njit(cache=True, parallel=True)
def force_pass(D, W, P, WC, B, K, npairs, nwc, nb, dt, p, nchunk, chunk_breaks):
    """Pairs, wall contacts and bonds in one parallel region (one barrier per step).

    Displacement increments are velocities × ``dt`` (0: forces at the current positions with
    no increment). Breaks are flagged in ``B.brk`` (mode, else 0) and ``chunk_breaks[c]``
    counts those of chunk c; the force of a breaking bond is kept (it is the reference "just
    before the break") until the crack pass removes it. Pair and wall-contact shear histories
    are double-buffered (read row p, write row 1 − p); the bond history ``B.h`` (F̄_n, F̄_s, M̄
    per bond) is updated in place (``B.fn, B.fs, B.m`` are its (2, nb) views, both rows alike).
    """
    d_x = D.x
    d_y = D.y
    d_vx = D.vx
    d_vy = D.vy
    d_om = D.om
    d_r = D.r
    d_mat = D.mat
    k_emod = K.emod
    k_kratio = K.kratio
    k_fric = K.fric
    p_pi = P.pi
    p_pj = P.pj
    p_fs = P.fs
    p_fx = P.fx
    p_fy = P.fy
    p_ti = P.ti
    p_tj = P.tj
    p_live = P.live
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
    b_i = B.i
    b_j = B.j
    b_rbar = B.rbar
    b_kn = B.kn
    b_ks = B.ks
    b_ten = B.ten
    b_coh = B.coh
    b_fset = B.fset
    f_tanphi = B.fset_tanphi
    f_beta = B.fset_beta
    b_h = B.h
    b_state = B.state
    b_fx = B.fx
    b_fy = B.fy
    b_ti = B.ti
    b_tj = B.tj
    b_brk = B.brk
    q = 1 - p
    knw = 2.0 * k_emod[3]  # wall class 3: k_n = 2 t E*
    ksw = knw / k_kratio[3]
    muw = k_fric[3]
    for c in prange(nchunk):
        for k in range(c * npairs // nchunk, (c + 1) * npairs // nchunk):
            i = p_pi[k]
            j = p_pj[k]
            if pair_apart(i, j, d_x, d_y, d_r):
                # all values of an apart pair are 0: written once, when it separates
                if p_live[k] != 0:
                    p_fs[p, k] = 0.0
                    p_fs[q, k] = 0.0
                    p_fx[k] = 0.0
                    p_fy[k] = 0.0
                    p_ti[k] = 0.0
                    p_tj[k] = 0.0
                    p_live[k] = 0
                continue
            fs, fx, fy, ti, tj = linear_pair(i, j, p_fs[p, k], dt, d_x, d_y, d_vx, d_vy, d_om,
                                             d_r, d_mat, k_emod, k_kratio, k_fric)  # fmt: skip
            p_fs[q, k] = fs
            p_fx[k] = fx
            p_fy[k] = fy
            p_ti[k] = ti
            p_tj[k] = tj
            if p_live[k] == 0:
                p_live[k] = 1
        for k in range(c * nwc // nchunk, (c + 1) * nwc // nchunk):
            fs, fx, fy, tq = linear_wall(wc_d[k], wc_w[k], wc_fs[p, k], dt, knw, ksw, muw, d_x,
                                         d_y, d_vx, d_vy, d_om, d_r, w_x0, w_y0, w_x1, w_y1, w_vx,
                                         w_vy, w_active)  # fmt: skip
            wc_fs[q, k] = fs
            wc_fx[k] = fx
            wc_fy[k] = fy
            wc_tq[k] = tq
        nbrk = 0
        for b in range(c * nb // nchunk, (c + 1) * nb // nchunk):
            if b_state[b] != 3:
                continue
            fn, fs, m, fx, fy, ti, tj, mode = pbond_pair(b, dt, b_i, b_j, b_rbar, b_kn, b_ks,
                                                         b_ten, b_coh, b_fset, f_tanphi, f_beta,
                                                         b_h, d_x, d_y, d_vx, d_vy, d_om,
                                                         d_r)  # fmt: skip
            b_h[b, 0] = fn
            b_h[b, 1] = fs
            b_h[b, 2] = m
            b_fx[b] = fx
            b_fy[b] = fy
            b_ti[b] = ti
            b_tj[b] = tj
            if mode != 0:  # B.brk is 0 for every intact bond (reset by the crack pass)
                b_brk[b] = mode
                nbrk += 1
        chunk_breaks[c] = nbrk


@njit(cache=True, inline="always")
def gather_rows(lo, hi, P, WC, B, d_fx, d_fy, d_tq):
    """Total contact force [N] and torque [N m] on discs lo..hi-1 into d_fx, d_fy, d_tq.

    Summed in a fixed order per disc: pairs where it is first (force −f), pairs where it is
    second (+f), bonds (adjacency entry ``b`` when it is ``B.i[b]``, else ``-1 - b``), then wall
    contacts. Called once per chunk inside a prange body (the bundle reads are hoisted here).
    """
    p_ptr = P.ptr
    p_fx = P.fx
    p_fy = P.fy
    p_ti = P.ti
    p_tj = P.tj
    p_in_ptr = P.in_ptr
    p_in_idx = P.in_idx
    p_live = P.live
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
    for d in range(lo, hi):
        fx = 0.0
        fy = 0.0
        tq = 0.0
        for k in range(p_ptr[d], p_ptr[d + 1]):
            if p_live[k] != 0:
                fx -= p_fx[k]
                fy -= p_fy[k]
                tq += p_ti[k]
        for a in range(p_in_ptr[d], p_in_ptr[d + 1]):
            k = p_in_idx[a]
            if p_live[k] != 0:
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
        d_fx[d] = fx
        d_fy[d] = fy
        d_tq[d] = tq


@njit(cache=True, parallel=True)
def gather(D, P, WC, B, n, nchunk):
    """Sum pair, bond and wall forces per disc into ``D.fx, D.fy, D.tq`` (no racing scatter)."""
    d_fx = D.fx
    d_fy = D.fy
    d_tq = D.tq
    for c in prange(nchunk):
        gather_rows(c * n // nchunk, (c + 1) * n // nchunk, P, WC, B, d_fx, d_fy, d_tq)
