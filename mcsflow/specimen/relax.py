"""Built-in genesis relaxation: frictionless linear discs, rigid clumps, four servo walls.

A compact DEM used only while the specimen is packed (radius growth, wall servo, floaters,
relaxation). Contacts are frictionless linear springs (normal only, no tension), with the class
modulus of Table 2: k_n = 2 min(R1, R2) t E* / (R1 + R2) for disc pairs and k_n = 2 t E*_wall for
the disc-wall contact (deformability method, :mod:`mcsflow.materials`). Frictionless genesis is the
usual choice for a dense, isotropic packing; the bonded model with friction is the engine's job.

Quasi-static genesis does not depend on inertia, so masses are scaled for speed (density scaling):
every free disc gets mass max(m, m_ref), m_ref the mass of a disc of the median radius; clumps
keep their real mass and inertia. Local damping α (PFC default 0.7) on every degree of freedom:
F_d = F − α |F| sign(v) per component.

Kernels: forces per disc in a ``prange`` over discs from a full (both directions) CSR neighbour
list with a Verlet skin, so each disc gathers its own sum (deterministic, no racing scatter);
clump sums in a ``prange`` over clumps from the member CSR. A block of steps runs in one compiled
call, which returns early with status 1 when the skin is used up (Python rebuilds the list).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit, prange

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

STATUS_DONE = 0
STATUS_REBUILD = 1


@njit(cache=True)
def _cell_sort(x: F64, y: F64, x0: float, y0: float, cell: float, ncx: int, ncy: int):  # type: ignore[no-untyped-def]
    n = x.size
    cid = np.empty(n, np.int64)
    for i in range(n):
        cx = min(max(int((x[i] - x0) / cell), 0), ncx - 1)
        cy = min(max(int((y[i] - y0) / cell), 0), ncy - 1)
        cid[i] = cy * ncx + cx
    start = np.zeros(ncx * ncy + 1, np.int64)
    for i in range(n):
        start[cid[i] + 1] += 1
    for c in range(ncx * ncy):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return cid, start, order


@njit(parallel=True, cache=True)
def _nlist_pass(  # type: ignore[no-untyped-def]
    x, y, r, clump, skin, rmax, cid, start, order, ncx, ncy, cell, cap, buf, cnt
):
    """One pass over an adaptive cell stencil: disc i looks ceil((r_i + r_max + skin) / cell)
    cells around its own; up to ``cap`` neighbours go to ``buf[i]``, their number to ``cnt``."""
    n = x.size
    for i in prange(n):
        c = cid[i]
        cx, cy = c % ncx, c // ncx
        reach = r[i] + rmax + skin
        kk = int(np.ceil(reach / cell))
        k = 0
        for gy in range(max(cy - kk, 0), min(cy + kk + 1, ncy)):
            for gx in range(max(cx - kk, 0), min(cx + kk + 1, ncx)):
                g = gy * ncx + gx
                for q in range(start[g], start[g + 1]):
                    j = order[q]
                    if j == i or (clump[i] >= 0 and clump[i] == clump[j]):
                        continue
                    dx, dy = x[j] - x[i], y[j] - y[i]
                    s = r[i] + r[j] + skin
                    if dx * dx + dy * dy < s * s:
                        if k < cap:
                            buf[i, k] = j
                        k += 1
        cnt[i] = k


@njit(cache=True)
def neighbour_list(  # type: ignore[no-untyped-def]
    x: F64, y: F64, r: F64, clump: I64, skin: float, x0: float, y0: float, x1: float, y1: float
):
    """Full CSR list: for each disc i, discs j != i (not in i's clump) with gap < skin.

    Returns (ptr (n+1,), idx). Cells of size 2 r_median + skin; the order of each disc's
    neighbours depends only on the positions (cells visited in a fixed order, discs in a cell
    by index), so force sums are deterministic for any thread count. O(n).
    """
    n = x.size
    if n == 0:
        return np.zeros(1, np.int64), np.zeros(0, np.int64)
    rmax = r.max()
    cell = 2.0 * np.median(r) + skin
    ncx = max(1, int((x1 - x0) / cell))
    ncy = max(1, int((y1 - y0) / cell))
    cell = max((x1 - x0) / ncx, (y1 - y0) / ncy)
    cid, start, order = _cell_sort(x, y, x0, y0, cell, ncx, ncy)
    cap = 24
    while True:
        buf = np.empty((n, cap), np.int64)
        cnt = np.zeros(n, np.int64)
        _nlist_pass(x, y, r, clump, skin, rmax, cid, start, order, ncx, ncy, cell, cap, buf, cnt)
        need = cnt.max()
        if need <= cap:
            break
        cap = need
    ptr = np.zeros(n + 1, np.int64)
    for i in range(n):
        ptr[i + 1] = ptr[i] + cnt[i]
    idx = np.empty(ptr[n], np.int64)
    for i in range(n):
        for t in range(cnt[i]):
            idx[ptr[i] + t] = buf[i, t]
    return ptr, idx


@njit(parallel=True, cache=True)
def disc_forces(
    x: F64,
    y: F64,
    r: F64,
    mat: I64,
    emod: F64,
    ptr: I64,
    idx: I64,
    walls: F64,
    e_wall: float,
    fx: F64,
    fy: F64,
    ncont: I64,
) -> None:
    """Contact force on each disc [N] (frictionless linear, no tension) and its number of
    contacts (discs and walls) in ``ncont``.

    ``emod`` (3,) E* per class id mat_i + mat_j [Pa]; ``walls`` (4,) = x_left, x_right, y_bottom,
    y_top [m]; disc-wall stiffness 2 E*_wall (t = 1).
    """
    n = x.size
    kw = 2.0 * e_wall
    xl, xr, yb, yt = walls[0], walls[1], walls[2], walls[3]
    for i in prange(n):
        fxi = 0.0
        fyi = 0.0
        nc = 0
        ri = r[i]
        for q in range(ptr[i], ptr[i + 1]):
            j = idx[q]
            dx, dy = x[j] - x[i], y[j] - y[i]
            s = ri + r[j]
            d2 = dx * dx + dy * dy
            if d2 < s * s and d2 > 0.0:
                d = math.sqrt(d2)
                k = 2.0 * min(ri, r[j]) * emod[mat[i] + mat[j]] / s
                f = k * (s - d) / d
                fxi -= f * dx
                fyi -= f * dy
                nc += 1
        ov = xl - (x[i] - ri)
        if ov > 0.0:
            fxi += kw * ov
            nc += 1
        ov = (x[i] + ri) - xr
        if ov > 0.0:
            fxi -= kw * ov
            nc += 1
        ov = yb - (y[i] - ri)
        if ov > 0.0:
            fyi += kw * ov
            nc += 1
        ov = (y[i] + ri) - yt
        if ov > 0.0:
            fyi -= kw * ov
            nc += 1
        fx[i] = fxi
        fy[i] = fyi
        ncont[i] = nc


@njit(cache=True)
def wall_loads(x: F64, y: F64, r: F64, cand: I64, walls: F64, e_wall: float, out: F64) -> None:
    """Sum of contact forces on each wall [N] (left, right, bottom, top; compression +) and the
    number of disc contacts on each (out[4:8]), over the candidate discs ``cand``."""
    kw = 2.0 * e_wall
    for w in range(8):
        out[w] = 0.0
    for q in range(cand.size):
        i = cand[q]
        ov = walls[0] - (x[i] - r[i])
        if ov > 0.0:
            out[0] += kw * ov
            out[4] += 1.0
        ov = (x[i] + r[i]) - walls[1]
        if ov > 0.0:
            out[1] += kw * ov
            out[5] += 1.0
        ov = walls[2] - (y[i] - r[i])
        if ov > 0.0:
            out[2] += kw * ov
            out[6] += 1.0
        ov = (y[i] + r[i]) - walls[3]
        if ov > 0.0:
            out[3] += kw * ov
            out[7] += 1.0


@njit(inline="always")
def _damp(f: float, v: float, alpha: float) -> float:
    if v > 0.0:
        return f - alpha * abs(f)
    if v < 0.0:
        return f + alpha * abs(f)
    return f


@njit(parallel=True, cache=True)
def integrate(
    n_free: int,
    x: F64,
    y: F64,
    vx: F64,
    vy: F64,
    fx: F64,
    fy: F64,
    mass: F64,
    cptr: I64,
    cmem: I64,
    cx: F64,
    cy: F64,
    cth: F64,
    cvx: F64,
    cvy: F64,
    com: F64,
    cmass: F64,
    cinertia: F64,
    cdx: F64,
    cdy: F64,
    cfx: F64,
    cfy: F64,
    ctq: F64,
    alpha: float,
    dt: float,
) -> None:
    """One damped explicit step (velocity Verlet / centred differences) of free discs and clumps."""
    for i in prange(n_free):
        ax = _damp(fx[i], vx[i], alpha) / mass[i]
        ay = _damp(fy[i], vy[i], alpha) / mass[i]
        vx[i] += ax * dt
        vy[i] += ay * dt
        x[i] += vx[i] * dt
        y[i] += vy[i] * dt
    nc = cx.size
    for c in prange(nc):
        sfx = 0.0
        sfy = 0.0
        stq = 0.0
        for q in range(cptr[c], cptr[c + 1]):
            m = cmem[q]
            sfx += fx[m]
            sfy += fy[m]
            stq += (x[m] - cx[c]) * fy[m] - (y[m] - cy[c]) * fx[m]
        cfx[c], cfy[c], ctq[c] = sfx, sfy, stq
        cvx[c] += _damp(sfx, cvx[c], alpha) / cmass[c] * dt
        cvy[c] += _damp(sfy, cvy[c], alpha) / cmass[c] * dt
        com[c] += _damp(stq, com[c], alpha) / cinertia[c] * dt
        cx[c] += cvx[c] * dt
        cy[c] += cvy[c] * dt
        cth[c] += com[c] * dt
        cs, sn = math.cos(cth[c]), math.sin(cth[c])
        for q in range(cptr[c], cptr[c + 1]):
            m = cmem[q]
            x[m] = cx[c] + cdx[q] * cs - cdy[q] * sn
            y[m] = cy[c] + cdx[q] * sn + cdy[q] * cs
            vx[m] = cvx[c] - com[c] * (y[m] - cy[c])
            vy[m] = cvy[c] + com[c] * (x[m] - cx[c])


@njit(cache=True)
def run_block(
    nsteps: int,
    n_free: int,
    x: F64,
    y: F64,
    r: F64,
    dr: F64,
    grow_left: I64,
    vx: F64,
    vy: F64,
    fx: F64,
    fy: F64,
    ncont: I64,
    mass: F64,
    mat: I64,
    emod: F64,
    e_wall: float,
    ptr: I64,
    idx: I64,
    wcand: I64,
    walls: F64,
    servo: F64,
    wload: F64,
    cptr: I64,
    cmem: I64,
    cx: F64,
    cy: F64,
    cth: F64,
    cvx: F64,
    cvy: F64,
    com: F64,
    cmass: F64,
    cinertia: F64,
    cdx: F64,
    cdy: F64,
    cfx: F64,
    cfy: F64,
    ctq: F64,
    alpha: float,
    dt: float,
    x_ref: F64,
    y_ref: F64,
    r_ref: F64,
    walls_ref: F64,
    skin: float,
) -> tuple[int, int]:
    """Advance up to ``nsteps`` steps; returns (status, steps done).

    Radius growth: free disc i grows by ``dr[i]`` per step while ``grow_left[0] > 0``.
    Wall servo (``servo`` = [on, σ_target (Pa), gain α_s, v_max (m/s)]): each wall moves outward
    at v = α_s (F − σ L) / (k_sum dt), clipped to v_max, F its load, L its current length, k_sum
    the stiffness of its contacts. Status 1: the Verlet skin is used up (rebuild and call again).
    """
    kw = 2.0 * e_wall
    for step in range(nsteps):
        disc_forces(x, y, r, mat, emod, ptr, idx, walls, e_wall, fx, fy, ncont)
        integrate(
            n_free, x, y, vx, vy, fx, fy, mass, cptr, cmem, cx, cy, cth, cvx, cvy, com,
            cmass, cinertia, cdx, cdy, cfx, cfy, ctq, alpha, dt,
        )  # fmt: skip
        if grow_left[0] > 0:
            for i in range(n_free):
                r[i] += dr[i]
            grow_left[0] -= 1
        wall_loads(x, y, r, wcand, walls, e_wall, wload)
        if servo[0] > 0.0:
            sig = servo[1]
            lx = walls[1] - walls[0]
            ly = walls[3] - walls[2]
            for w in range(4):
                length = ly if w < 2 else lx
                ksum = kw * max(wload[4 + w], 1.0)
                dv = servo[2] * (wload[w] - sig * length) / ksum
                vmax = servo[3] * dt
                dv = min(max(dv, -vmax), vmax)
                if w == 0 or w == 2:
                    walls[w] -= dv
                else:
                    walls[w] += dv
        if step % 8 == 7 or step == nsteps - 1:
            worst = 0.0
            for i in range(x.size):
                d = math.sqrt((x[i] - x_ref[i]) ** 2 + (y[i] - y_ref[i]) ** 2) + (r[i] - r_ref[i])
                worst = max(worst, d)
            wmove = 0.0
            for w in range(4):
                wmove = max(wmove, abs(walls[w] - walls_ref[w]))
            if 2.0 * worst > 0.8 * skin or worst + wmove > 0.8 * skin:
                return STATUS_REBUILD, step + 1
    return STATUS_DONE, nsteps


@njit(cache=True)
def energies(
    n_free: int,
    x: F64,
    y: F64,
    r: F64,
    vx: F64,
    vy: F64,
    fx: F64,
    fy: F64,
    mass: F64,
    mat: I64,
    emod: F64,
    ptr: I64,
    idx: I64,
    cvx: F64,
    cvy: F64,
    com: F64,
    cmass: F64,
    cinertia: F64,
    cfx: F64,
    cfy: F64,
) -> tuple[float, float, float, float, int]:
    """(kinetic energy [J/m], strain energy [J/m], mean unbalanced force [N], mean contact force
    [N], number of disc-disc contacts) with the genesis masses."""
    ke = 0.0
    unb = 0.0
    for i in range(n_free):
        ke += 0.5 * mass[i] * (vx[i] ** 2 + vy[i] ** 2)
        unb += math.sqrt(fx[i] ** 2 + fy[i] ** 2)
    for c in range(cvx.size):
        ke += 0.5 * cmass[c] * (cvx[c] ** 2 + cvy[c] ** 2) + 0.5 * cinertia[c] * com[c] ** 2
        unb += math.sqrt(cfx[c] ** 2 + cfy[c] ** 2)
    se = 0.0
    fsum = 0.0
    nct = 0
    for i in range(x.size):
        for q in range(ptr[i], ptr[i + 1]):
            j = idx[q]
            if j <= i:
                continue
            dx, dy = x[j] - x[i], y[j] - y[i]
            s = r[i] + r[j]
            d2 = dx * dx + dy * dy
            if d2 < s * s:
                k = 2.0 * min(r[i], r[j]) * emod[mat[i] + mat[j]] / s
                ov = s - math.sqrt(d2)
                se += 0.5 * k * ov * ov
                fsum += k * ov
                nct += 1
    nb = n_free + cvx.size
    return ke, se, unb / max(nb, 1), fsum / max(nct, 1), nct


@njit(cache=True)
def cell_stress(
    x: F64,
    y: F64,
    r: F64,
    mat: I64,
    emod: F64,
    ptr: I64,
    idx: I64,
    x0: float,
    y0: float,
    cw: float,
    ch: float,
    fd: F64,
    eps: F64,
    count: F64,
) -> None:
    """Σ f·d [N m], Σ relative overlap (R_i + R_j − d)/(R_i + R_j) [1] and count of the touching
    disc-disc pairs per cell of a grid: ``fd``, ``eps``, ``count`` shape (ncy, ncx), cell
    (cx, cy) = [x0 + cx cw, x0 + (cx + 1) cw) × [y0 + cy ch, …) [m], by pair midpoint (pairs
    outside the grid are skipped). Σ f·d / (2 A t) over a cell of area A is the mean pressure of
    the contact forces there (Love-Weber average stress, isotropic part)."""
    ncy, ncx = fd.shape
    fd[:] = 0.0
    eps[:] = 0.0
    count[:] = 0.0
    for i in range(x.size):
        for q in range(ptr[i], ptr[i + 1]):
            j = idx[q]
            if j <= i:
                continue
            dx, dy = x[j] - x[i], y[j] - y[i]
            s = r[i] + r[j]
            d2 = dx * dx + dy * dy
            if d2 < s * s:
                d = math.sqrt(d2)
                k = 2.0 * min(r[i], r[j]) * emod[mat[i] + mat[j]] / s
                u = (0.5 * (x[i] + x[j]) - x0) / cw
                v = (0.5 * (y[i] + y[j]) - y0) / ch
                if u < 0.0 or v < 0.0 or u >= ncx or v >= ncy:
                    continue
                cx, cy = int(u), int(v)
                fd[cy, cx] += k * (s - d) * d
                eps[cy, cx] += (s - d) / s
                count[cy, cx] += 1.0


def pair_stress(
    x: F64, y: F64, r: F64, mat: I64, emod: F64, ptr: I64, idx: I64, window: F64
) -> tuple[float, float, int]:
    """(Σ f·d [N m], Σ relative overlap [1], count) of the touching disc-disc pairs whose
    midpoint lies in ``window`` = (x0, x1, y0, y1) [m]: :func:`cell_stress` on one cell."""
    fd, eps, n = np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1))
    cell_stress(
        x, y, r, mat, emod, ptr, idx, window[0], window[2],
        window[1] - window[0], window[3] - window[2], fd, eps, n,
    )  # fmt: skip
    return float(fd[0, 0]), float(eps[0, 0]), int(n[0, 0])
