"""Read-only measures over the pair, wall-contact and bond rows: contact counts, the discs in
contact, strain energy.

A history sample asks for ``in_contact`` and ``strain_energy`` once per
``output.history_every`` steps. The touch test is the one of
:meth:`~mcsflow.engine.diagnostics.Diagnostics.contacts`: overlap R_i + R_j − hypot(Δx, Δy) > 0.
``contact_counts`` is one serial pass over the rows (no sort, no temporaries); ``in_contact``
runs per disc over its adjacency lists in parallel (each disc writes its own row);
``strain_energy`` writes one term per row in parallel and sums them serially in row order.
"""

import math

from numba import njit, prange


@njit(cache=True, inline="always")
def _touch(i, j, x, y, r) -> bool:
    """The touch test of ``contact_counts`` for the pair (i, j) of the neighbour list."""
    return r[i] + r[j] - math.hypot(x[j] - x[i], y[j] - y[i]) > 0.0


@njit(cache=True)
def _bonded_intact(i, j, b_i, b_j, b_state, adj_ptr, adj):
    """True when discs i and j (i < j) share an intact bond (adjacency of i, short)."""
    for a in range(adj_ptr[i], adj_ptr[i + 1]):
        b = adj[a]
        if b < 0:
            b = -1 - b
        if b_state[b] == 3 and ((b_i[b] == i and b_j[b] == j) or (b_i[b] == j and b_j[b] == i)):
            return True
    return False


@njit(cache=True)
def contact_counts(
    x, y, r, p_i, p_j, npairs, b_i, b_j, b_state, adj_ptr, adj, wc_d, wc_fx, wc_fy, nwc, walls, out
):
    """Contacts per disc into ``out`` (n,) int64: touching disc pairs and intact bonds, a pair
    counted once when it is both, plus (``walls``) wall contacts that carry a force."""
    n = x.shape[0]
    for d in range(n):
        out[d] = 0
    for k in range(npairs):
        i = p_i[k]
        j = p_j[k]
        if _touch(i, j, x, y, r) and not _bonded_intact(i, j, b_i, b_j, b_state, adj_ptr, adj):
            out[i] += 1
            out[j] += 1
    for b in range(b_i.shape[0]):
        if b_state[b] == 3:
            out[b_i[b]] += 1
            out[b_j[b]] += 1
    if walls:
        for k in range(nwc):
            if wc_fx[k] != 0.0 or wc_fy[k] != 0.0:
                out[wc_d[k]] += 1


@njit(cache=True, inline="always")
def _has_contact(
    d, x, y, r, p_pi, p_pj, p_ptr, p_in_ptr, p_in_idx, b_state, adj_ptr, adj, wc_ptr, wc_fx,
    wc_fy, walls,
) -> bool:  # fmt: skip
    """True at disc d's first contact: an intact bond, a touching pair (as first disc through
    ``p_ptr``, as second through ``p_in_ptr``/``p_in_idx``) or, with ``walls``, a wall contact
    that carries a force."""
    for a in range(adj_ptr[d], adj_ptr[d + 1]):
        b = adj[a]
        if b_state[b if b >= 0 else -1 - b] == 3:
            return True
    for k in range(p_ptr[d], p_ptr[d + 1]):
        if _touch(d, p_pj[k], x, y, r):
            return True
    for a in range(p_in_ptr[d], p_in_ptr[d + 1]):
        if _touch(p_pi[p_in_idx[a]], d, x, y, r):
            return True
    if walls:
        for k in range(wc_ptr[d], wc_ptr[d + 1]):
            if wc_fx[k] != 0.0 or wc_fy[k] != 0.0:
                return True
    return False


@njit(cache=True, parallel=True)
def in_contact(
    x, y, r, p_pi, p_pj, p_ptr, p_in_ptr, p_in_idx, b_state, adj_ptr, adj, wc_ptr, wc_fx, wc_fy,
    walls, nchunk, out,
):  # fmt: skip
    """``out[d]`` (n,) uint8 = 1 when ``contact_counts(walls)[d] > 0``, else 0
    (:func:`_has_contact`, the same touch test); chunks of discs in parallel."""
    n = x.shape[0]
    for c in prange(nchunk):
        for d in range(c * n // nchunk, (c + 1) * n // nchunk):
            hit = _has_contact(d, x, y, r, p_pi, p_pj, p_ptr, p_in_ptr, p_in_idx, b_state,
                               adj_ptr, adj, wc_ptr, wc_fx, wc_fy, walls)  # fmt: skip
            out[d] = 1 if hit else 0


@njit(cache=True, parallel=True)
def strain_energy(
    x, y, r, mat, p_i, p_j, p_fs, npairs, emod, kratio, wc_fx, wc_fy, wc_fs, nwc,
    b_state, b_rbar, b_kn, b_ks, b_h, thickness, nchunk, terms,
):  # fmt: skip
    """Elastic energy [J per m of thickness ``thickness``] of the linear springs of touching
    pairs (½ k_n δ² + ½ F_s²/k_s, k_n = 2 t E* min(R_i, R_j)/(R_i + R_j) of class mat_i + mat_j,
    k_s = k_n/κ*), of the wall springs (class 3, k_n = 2 t E*) and of the intact bonds
    (½ F̄_n²/(k̄_n A) + ½ F̄_s²/(k̄_s A) + ½ M̄²/(k̄_n I), A = 2 R̄ t, I = 2 R̄³ t/3).

    ``p_fs``, ``wc_fs`` are the current rows of the double-buffered histories; ``b_h`` (nb, 3) is
    the bond history record (F̄_n, F̄_s, M̄ per bond, updated in place). The term of every row
    (0 for a pair apart, a wall contact without force or a broken bond) is computed in
    parallel into ``terms`` (at least npairs + nwc + nb rows), then summed serially in row
    order (pairs, wall contacts, bonds): the sum does not depend on the thread count. The
    terms are ≥ 0 and the sum starts at +0, so a zero term leaves it unchanged."""
    nb = b_state.shape[0]
    knw = 2.0 * thickness * emod[3]
    ksw = knw / kratio[3]
    for c in prange(nchunk):
        for k in range(c * npairs // nchunk, (c + 1) * npairs // nchunk):
            i = p_i[k]
            j = p_j[k]
            dx = x[j] - x[i]
            dy = y[j] - y[i]
            rs = r[i] + r[j]
            t = 0.0
            # a pair clearly apart (|Δx|² above (R_i + R_j)² by 1e-9) cannot have ov > 0:
            # skip the hypot; near the touch the test is the exact one
            if dx * dx + dy * dy <= rs * rs * (1.0 + 1e-9):
                ov = rs - math.hypot(dx, dy)
                if ov > 0.0:
                    cl = mat[i] + mat[j]
                    kn = 2.0 * thickness * min(r[i], r[j]) * emod[cl] / rs
                    t = 0.5 * (kn * ov * ov + p_fs[k] * p_fs[k] * kratio[cl] / kn)
            terms[k] = t
        for k in range(c * nwc // nchunk, (c + 1) * nwc // nchunk):
            fx = wc_fx[k]
            fy = wc_fy[k]
            t = 0.0
            if fx != 0.0 or fy != 0.0:
                fs = wc_fs[k]
                fn2 = max(fx * fx + fy * fy - fs * fs, 0.0)
                t = 0.5 * (fn2 / knw + fs * fs / ksw)
            terms[npairs + k] = t
        for b in range(c * nb // nchunk, (c + 1) * nb // nchunk):
            t = 0.0
            if b_state[b] == 3:
                rb = b_rbar[b]
                area = 2.0 * rb * thickness
                inert = (2.0 / 3.0) * rb * rb * rb * thickness
                fn = b_h[b, 0]
                fs = b_h[b, 1]
                m = b_h[b, 2]
                t = 0.5 * (
                    fn * fn / (b_kn[b] * area)
                    + fs * fs / (b_ks[b] * area)
                    + m * m / (b_kn[b] * inert)
                )
            terms[npairs + nwc + b] = t
    e = 0.0
    for k in range(npairs + nwc + nb):
        e += terms[k]
    return e
