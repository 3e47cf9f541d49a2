"""Kernels of the quasi-static controls (specimen genesis): radius growth inside the step loop,
the wall stress servo, the balance measures and the per-cell contact stress.

Radius growth: while ``iv[IV_GROW_LEFT] > 0`` every disc grows by ``D.dr`` [m] per step, right
after the motion of the step (masses unchanged); the step loop counts the growth since the last
neighbour rebuild in ``fp[FP_GROWN]`` and rebuilds when the largest displacement plus that growth
exceeds half the skin (two discs close their gap by at most twice that).

Wall servo (``iv[IV_SERVO] = 1``): after each force pass, every wall with ``W.sv_gain > 0`` gets
the velocity v = −clip(G (F − σ L) / (k_n,wall max(N_c, 1) Δt), ±v_max) n, F = Σ f·n the normal
load of its N_c touching discs [N per m], n = (``sv_nx``, ``sv_ny``) the unit normal toward the
discs, σ = ``sv_target`` [Pa], L = ``sv_len`` [m], G = ``sv_gain`` [1]: PFC's servo
v = G' (σ_meas − σ) with G' = G L / (k_n N_c Δt), i.e. the wall moves by G × the overlap error
of its contacts per step (outward when overloaded). Applied at the next step's wall motion.
"""

import math

from numba import njit, prange


@njit(cache=True, inline="always")
def _pair_geometry(D, P, k):
    """Discs (i, j) of pair row k, branch vector (dx, dy) [m], R_i + R_j [m] and d² [m²]."""
    i = P.pi[k]
    j = P.pj[k]
    dx = D.x[j] - D.x[i]
    dy = D.y[j] - D.y[i]
    return i, j, dx, dy, D.r[i] + D.r[j], dx * dx + dy * dy


@njit(cache=True, parallel=True)
def grow_radii(D, n):
    """R_i += dR_i for every disc (``D.dr`` [m per step])."""
    d_r = D.r
    d_dr = D.dr
    for i in prange(n):
        d_r[i] += d_dr[i]


@njit(cache=True)
def servo_walls(W, WC, K, nwc, dt, load, count):
    """Set the servo walls' velocities from their contact loads (module docstring).

    ``load`` and ``count`` (nw,) are work arrays (the normal load F [N per m] and N_c of each
    wall on return).
    """
    nw = W.x0.shape[0]
    for w in range(nw):
        load[w] = 0.0
        count[w] = 0.0
    for k in range(nwc):
        fx = WC.fx[k]
        fy = WC.fy[k]
        if fx != 0.0 or fy != 0.0:
            w = WC.w[k]
            load[w] += fx * W.sv_nx[w] + fy * W.sv_ny[w]
            count[w] += 1.0
    knw = 2.0 * K.emod[3]
    for w in range(nw):
        g = W.sv_gain[w]
        if g <= 0.0 or W.active[w] == 0:
            continue
        v = g * (load[w] - W.sv_target[w] * W.sv_len[w]) / (knw * max(count[w], 1.0) * dt)
        vmax = W.sv_vmax[w]
        v = min(max(v, -vmax), vmax)
        W.vx[w] = -v * W.sv_nx[w]
        W.vy[w] = -v * W.sv_ny[w]


@njit(cache=True)
def balance(D, C, P, WC, K, npairs, nwc, p, gx, gy, counts, out):
    """Balance measures of the model with the discs' last gathered forces.

    ``out`` (5,): kinetic energy of the free discs and clumps [J per m], elastic energy of the
    disc-disc springs 0.5 (F_n²/k_n + F_s²/k_s) [J per m], mean unbalanced force |ΣF + m g| over
    free discs and clumps [N per m], mean normal force of the touching disc-disc contacts [N per
    m], their number. ``counts`` (n,): touching discs + touching walls of each disc.
    """
    n = D.x.shape[0]
    for i in range(n):
        counts[i] = 0
    ke = 0.0
    unb = 0.0
    nbody = 0
    for i in range(n):
        if D.clump[i] >= 0:
            continue
        m = D.m[i]
        ke += 0.5 * m * (D.vx[i] ** 2 + D.vy[i] ** 2) + 0.5 * D.inertia[i] * D.om[i] ** 2
        unb += math.sqrt((D.fx[i] + m * gx) ** 2 + (D.fy[i] + m * gy) ** 2)
        nbody += 1
    for c in range(C.x.shape[0]):
        m = C.m[c]
        ke += 0.5 * m * (C.vx[c] ** 2 + C.vy[c] ** 2) + 0.5 * C.inertia[c] * C.om[c] ** 2
        fx = m * gx
        fy = m * gy
        for q in range(C.ptr[c], C.ptr[c + 1]):
            fx += D.fx[C.mem[q]]
            fy += D.fy[C.mem[q]]
        unb += math.sqrt(fx * fx + fy * fy)
        nbody += 1
    se = 0.0
    fsum = 0.0
    nct = 0
    for k in range(npairs):
        i, j, dx, dy, rs, d2 = _pair_geometry(D, P, k)
        if d2 >= rs * rs or d2 == 0.0:
            continue
        d = math.sqrt(d2)
        fn = (P.fx[k] * dx + P.fy[k] * dy) / d
        cls = D.mat[i] + D.mat[j]
        kn = 2.0 * min(D.r[i], D.r[j]) * K.emod[cls] / rs
        fs = P.fs[p, k]
        se += 0.5 * (fn * fn / kn + fs * fs * K.kratio[cls] / kn)
        fsum += fn
        nct += 1
        counts[i] += 1
        counts[j] += 1
    for k in range(nwc):
        if WC.fx[k] != 0.0 or WC.fy[k] != 0.0:
            counts[WC.d[k]] += 1
    out[0] = ke
    out[1] = se
    out[2] = unb / max(nbody, 1)
    out[3] = fsum / max(nct, 1)
    out[4] = nct


@njit(cache=True)
def cell_stress(D, P, npairs, x0, y0, cw, ch, fd, eps, count):
    """Σ f·l [N m per m], Σ relative overlap (R_i + R_j − d)/(R_i + R_j) [1] and the count of
    the touching disc-disc pairs per cell of a grid, by pair midpoint.

    ``fd``, ``eps``, ``count`` shape (ncy, ncx); cell (cx, cy) = [x0 + cx cw, x0 + (cx + 1) cw)
    × [y0 + cy ch, …) [m]; pairs outside the grid are skipped. f is the stored pair force on j
    and l = x_j − x_i the branch vector, so Σ f·l / (2 A t) over a cell of area A is the mean
    pressure of its contact forces (Love-Weber average stress, isotropic part).
    """
    ncy, ncx = fd.shape
    for a in range(ncy):
        for b in range(ncx):
            fd[a, b] = 0.0
            eps[a, b] = 0.0
            count[a, b] = 0.0
    for k in range(npairs):
        i, j, dx, dy, rs, d2 = _pair_geometry(D, P, k)
        if d2 >= rs * rs:
            continue
        u = (0.5 * (D.x[i] + D.x[j]) - x0) / cw
        v = (0.5 * (D.y[i] + D.y[j]) - y0) / ch
        if u < 0.0 or v < 0.0 or u >= ncx or v >= ncy:
            continue
        cx = int(u)
        cy = int(v)
        fd[cy, cx] += P.fx[k] * dx + P.fy[k] * dy
        eps[cy, cx] += (rs - math.sqrt(d2)) / rs
        count[cy, cx] += 1.0
