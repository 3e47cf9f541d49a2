"""Cell-list neighbour search with a Verlet skin; contact history carried across rebuilds.

A pair (i < j) is listed when |x_j − x_i| < (R_i + R_j)·mul + add (neighbour list: mul = 1,
add = skin). Discs of one clump are never paired. Cost O(N): a counting sort of discs into cells
of about 2 × the mean radius (+ add), then a count pass and a fill pass over discs (parallel, each
disc scans the cells within its own largest cutoff and writes only its own segment), per-disc
segments sorted by j (deterministic order, independent of the cell size).
"""

import numpy as np
from numba import njit, prange

from mcsflow.engine.kernels.contact_wall import closest_on_segment


@njit(cache=True)
def cell_grid(x, y, n, cell):
    """Counting sort of discs into square cells of side >= ``cell`` [m].

    Returns (xmin, ymin, cell, ncx, ncy, cstart (ncell+1,), items (n,)).
    """
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    for i in range(n):
        xmin = min(xmin, x[i])
        xmax = max(xmax, x[i])
        ymin = min(ymin, y[i])
        ymax = max(ymax, y[i])
    if n == 0:
        xmin = ymin = 0.0
        xmax = ymax = 1.0
    w = max(xmax - xmin, 1e-300)
    h = max(ymax - ymin, 1e-300)
    # keep the grid at most ~4 cells per disc (a sparse cloud widens the cells)
    while (int(w / cell) + 1) * (int(h / cell) + 1) > 4 * n + 16:
        cell *= 1.5
    ncx = int(w / cell) + 1
    ncy = int(h / cell) + 1
    ncell = ncx * ncy
    cstart = np.zeros(ncell + 1, dtype=np.int64)
    cid = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx = min(int((x[i] - xmin) / cell), ncx - 1)
        cy = min(int((y[i] - ymin) / cell), ncy - 1)
        c = cy * ncx + cx
        cid[i] = c
        cstart[c + 1] += 1
    for c in range(ncell):
        cstart[c + 1] += cstart[c]
    fill = cstart[:-1].copy()
    items = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cid[i]
        items[fill[c]] = i
        fill[c] += 1
    return xmin, ymin, cell, ncx, ncy, cstart, items


@njit(cache=True, inline="always")
def _scan(i, x, y, r, clump, mul, add, reach, xmin, ymin, cell, ncx, ncy, cstart, items, out,
          start):  # fmt: skip
    """Count (out is None-like: start < 0) or write the j > i neighbours of disc i.

    Disc i scans the cells within R_i·mul + ``reach`` of its own (``reach`` = R_max·mul + add ≥
    every R_j·mul + add), so cells may be smaller than the largest cutoff: with a wide size
    distribution small discs look at fewer candidates.
    """
    cx = min(int((x[i] - xmin) / cell), ncx - 1)
    cy = min(int((y[i] - ymin) / cell), ncy - 1)
    kk = int((r[i] * mul + reach) / cell) + 1
    cnt = 0
    ci = clump[i]
    for gy in range(max(cy - kk, 0), min(cy + kk + 1, ncy)):
        for gx in range(max(cx - kk, 0), min(cx + kk + 1, ncx)):
            c = gy * ncx + gx
            for q in range(cstart[c], cstart[c + 1]):
                j = items[q]
                if j <= i:
                    continue
                if ci >= 0 and clump[j] == ci:
                    continue
                dx = x[j] - x[i]
                dy = y[j] - y[i]
                cut = (r[i] + r[j]) * mul + add
                if dx * dx + dy * dy < cut * cut:
                    if start >= 0:
                        out[start + cnt] = j
                    cnt += 1
    if start >= 0:
        # insertion sort of the segment by j
        for a in range(start + 1, start + cnt):
            v = out[a]
            b = a - 1
            while b >= start and out[b] > v:
                out[b + 1] = out[b]
                b -= 1
            out[b + 1] = v
    return cnt


@njit(cache=True, parallel=True)
def count_pairs(x, y, r, clump, n, mul, add, reach, grid, counts):
    """Per-disc count of j > i neighbours into ``counts`` (n,); returns the total."""
    xmin, ymin, cell, ncx, ncy, cstart, items = grid
    dummy = np.empty(0, dtype=np.int64)
    for i in prange(n):
        counts[i] = _scan(i, x, y, r, clump, mul, add, reach, xmin, ymin, cell, ncx, ncy, cstart,
                          items, dummy, -1)  # fmt: skip
    tot = 0
    for i in range(n):
        tot += counts[i]
    return tot


@njit(cache=True, parallel=True)
def fill_pairs(x, y, r, clump, n, mul, add, reach, grid, ptr, pi, pj):
    """Write the sorted neighbours of every disc into its CSR segment ``ptr[i]:ptr[i+1]``."""
    xmin, ymin, cell, ncx, ncy, cstart, items = grid
    for i in prange(n):
        s = ptr[i]
        _scan(i, x, y, r, clump, mul, add, reach, xmin, ymin, cell, ncx, ncy, cstart, items, pj,
              s)  # fmt: skip
        for k in range(s, ptr[i + 1]):
            pi[k] = i


@njit(cache=True)
def pairs_within(x, y, r, clump, mul, add):
    """All pairs i < j with distance < (R_i + R_j)·mul + add; returns (i, j) int64 arrays."""
    n = x.shape[0]
    rmax, rmean = _radius_stats(r, n)
    reach = rmax * mul + add
    grid = cell_grid(x, y, n, 2.0 * rmean * mul + add)
    counts = np.zeros(n, dtype=np.int64)
    tot = count_pairs(x, y, r, clump, n, mul, add, reach, grid, counts)
    ptr = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        ptr[i + 1] = ptr[i] + counts[i]
    pi = np.empty(tot, dtype=np.int64)
    pj = np.empty(tot, dtype=np.int64)
    fill_pairs(x, y, r, clump, n, mul, add, reach, grid, ptr, pi, pj)
    return pi, pj


@njit(cache=True)
def _radius_stats(r, n):
    """(largest, mean) radius [m] of the first n discs."""
    rmax = 0.0
    tot = 0.0
    for i in range(n):
        rmax = max(rmax, r[i])
        tot += r[i]
    return rmax, tot / max(n, 1)


@njit(cache=True, inline="always")
def _wall_in_reach(d, w, D, W, skin):
    """Wall w is active and its nearest point is closer than R_d + skin to disc d's centre."""
    if W.active[w] == 0:
        return False
    qx, qy = closest_on_segment(D.x[d], D.y[d], W.x0[w], W.y0[w], W.x1[w], W.y1[w])
    dx = D.x[d] - qx
    dy = D.y[d] - qy
    cut = D.r[d] + skin
    return dx * dx + dy * dy < cut * cut


@njit(cache=True)
def _count_wall(D, W, n, skin, counts):
    """Walls in reach of each disc into ``counts`` (n,); returns the total. The arrays are taken
    out of the bundles first: read through the fields inside the double loop this pass cost
    ~35 % of a rebuild (18k discs, 4 walls; measured)."""
    d_x = D.x
    d_y = D.y
    d_r = D.r
    w_x0 = W.x0
    w_y0 = W.y0
    w_x1 = W.x1
    w_y1 = W.y1
    w_active = W.active
    nw = w_x0.shape[0]
    tot = 0
    for d in range(n):
        c = 0
        px = d_x[d]
        py = d_y[d]
        cut = d_r[d] + skin
        for w in range(nw):
            if w_active[w] == 0:
                continue
            qx, qy = closest_on_segment(px, py, w_x0[w], w_y0[w], w_x1[w], w_y1[w])
            if (px - qx) ** 2 + (py - qy) ** 2 < cut * cut:
                c += 1
        counts[d] = c
        tot += c
    return tot


@njit(cache=True)
def rebuild(D, W, P, WC, iv, n, skin, rmax, p, npairs_old, nwc_old):
    """Rebuild pairs and disc-wall contacts, keeping shear history (row ``p``) of kept pairs.

    Returns 0 on success, or the capacity needed (> 0) with ``-1`` pairs / ``-2`` walls encoded
    as (needed, which) so the caller can grow arrays first (nothing is modified then).
    """
    _, rmean = _radius_stats(D.r, n)
    grid = cell_grid(D.x, D.y, n, 2.0 * rmean + skin)
    counts = np.zeros(n, dtype=np.int64)
    tot = count_pairs(D.x, D.y, D.r, D.clump, n, 1.0, skin, rmax + skin, grid, counts)
    if tot > P.pj.shape[0]:
        return tot, 1
    wcounts = np.zeros(n, dtype=np.int64)
    wtot = _count_wall(D, W, n, skin, wcounts)
    if wtot > WC.w.shape[0]:
        return wtot, 2
    # ---- disc-disc pairs
    old_ptr = P.ptr.copy()
    old_j = P.pj[:npairs_old].copy()
    old_fs = P.fs[p, :npairs_old].copy()
    P.ptr[0] = 0
    for i in range(n):
        P.ptr[i + 1] = P.ptr[i] + counts[i]
    fill_pairs(D.x, D.y, D.r, D.clump, n, 1.0, skin, rmax + skin, grid, P.ptr, P.pi, P.pj)
    _carry_history(P, old_ptr, old_j, old_fs, n, p)
    # transpose (pairs by their second disc), in pair order: deterministic
    for i in range(n + 1):
        P.in_ptr[i] = 0
    for k in range(tot):
        P.in_ptr[P.pj[k] + 1] += 1
    for i in range(n):
        P.in_ptr[i + 1] += P.in_ptr[i]
    fill = P.in_ptr[:-1].copy()
    for k in range(tot):
        j = P.pj[k]
        P.in_idx[fill[j]] = k
        fill[j] += 1
    # ---- disc-wall contacts
    old_wptr = WC.ptr.copy()
    old_w = WC.w[:nwc_old].copy()
    old_wfs = WC.fs[p, :nwc_old].copy()
    nw = W.x0.shape[0]
    k = 0
    WC.ptr[0] = 0
    for d in range(n):
        if wcounts[d] > 0:
            for w in range(nw):
                if _wall_in_reach(d, w, D, W, skin):
                    WC.d[k] = d
                    WC.w[k] = w
                    fs = 0.0
                    for q in range(old_wptr[d], old_wptr[d + 1]):
                        if old_w[q] == w:
                            fs = old_wfs[q]
                    WC.fs[p, k] = fs
                    k += 1
        WC.ptr[d + 1] = k
    for i in range(n):
        D.xref[i] = D.x[i]
        D.yref[i] = D.y[i]
    for w in range(nw):
        W.xref[w] = W.x0[w]
        W.yref[w] = W.y0[w]
    iv[1] = tot
    iv[2] = wtot
    iv[10] += 1
    return 0, 0


@njit(cache=True, parallel=True)
def _carry_history(P, old_ptr, old_j, old_fs, n, p):
    ptr = P.ptr
    pj = P.pj
    fsa = P.fs
    live = P.live
    for i in prange(n):
        a = old_ptr[i]
        b = old_ptr[i + 1]
        for k in range(ptr[i], ptr[i + 1]):
            j = pj[k]
            fs = 0.0
            while a < b and old_j[a] < j:
                a += 1
            if a < b and old_j[a] == j:
                fs = old_fs[a]
            fsa[p, k] = fs
            live[k] = 1  # the next force pass writes every value of the pair


@njit(cache=True)
def needs_rebuild(D, W, n, half_skin, grown):
    """True when a disc has moved more than half the skin less the radius growth ``grown`` [m]
    since the last rebuild, or a wall more than half the skin."""
    h2 = half_skin * half_skin
    lim = half_skin - grown
    if lim <= 0.0:
        return True
    l2 = lim * lim
    for i in range(n):
        dx = D.x[i] - D.xref[i]
        dy = D.y[i] - D.yref[i]
        if dx * dx + dy * dy > l2:
            return True
    return walls_moved(W, h2)


@njit(cache=True)
def walls_moved(W, h2):
    """True when a wall moved more than √h2 [m] since the last rebuild."""
    for w in range(W.x0.shape[0]):
        dx = W.x0[w] - W.xref[w]
        dy = W.y0[w] - W.yref[w]
        if dx * dx + dy * dy > h2:
            return True
    return False
