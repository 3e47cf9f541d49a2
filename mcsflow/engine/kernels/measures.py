"""Read-only measures over the pair, wall-contact and bond rows: contact counts, strain energy.

Serial single passes (a history sample asks for them once per ``output.history_every`` steps):
no sort, no temporary arrays of the pair count. The touch test is the one of
:meth:`~mcsflow.engine.diagnostics.Diagnostics.contacts`: overlap R_i + R_j − hypot(Δx, Δy) > 0.
"""

import math

from numba import njit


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
        touch = r[i] + r[j] - math.hypot(x[j] - x[i], y[j] - y[i]) > 0.0
        if touch and not _bonded_intact(i, j, b_i, b_j, b_state, adj_ptr, adj):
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


@njit(cache=True)
def strain_energy(
    x, y, r, mat, p_i, p_j, p_fs, npairs, emod, kratio, wc_fx, wc_fy, wc_fs, nwc,
    b_state, b_rbar, b_kn, b_ks, b_h, thickness,
):  # fmt: skip
    """Elastic energy [J per m of thickness ``thickness``] of the linear springs of touching
    pairs (½ k_n δ² + ½ F_s²/k_s, k_n = 2 t E* min(R_i, R_j)/(R_i + R_j) of class mat_i + mat_j,
    k_s = k_n/κ*), of the wall springs (class 3, k_n = 2 t E*) and of the intact bonds
    (½ F̄_n²/(k̄_n A) + ½ F̄_s²/(k̄_s A) + ½ M̄²/(k̄_n I), A = 2 R̄ t, I = 2 R̄³ t/3).

    ``p_fs``, ``wc_fs`` are the current rows of the double-buffered histories; ``b_h`` (nb, 3) is
    the bond history record (F̄_n, F̄_s, M̄ per bond, updated in place)."""
    e = 0.0
    for k in range(npairs):
        i = p_i[k]
        j = p_j[k]
        ov = r[i] + r[j] - math.hypot(x[j] - x[i], y[j] - y[i])
        if ov > 0.0:
            c = mat[i] + mat[j]
            kn = 2.0 * thickness * min(r[i], r[j]) * emod[c] / (r[i] + r[j])
            e += 0.5 * (kn * ov * ov + p_fs[k] * p_fs[k] * kratio[c] / kn)
    if nwc > 0:
        knw = 2.0 * thickness * emod[3]
        ksw = knw / kratio[3]
        for k in range(nwc):
            fx = wc_fx[k]
            fy = wc_fy[k]
            if fx != 0.0 or fy != 0.0:
                fs = wc_fs[k]
                fn2 = max(fx * fx + fy * fy - fs * fs, 0.0)
                e += 0.5 * (fn2 / knw + fs * fs / ksw)
    for b in range(b_state.shape[0]):
        if b_state[b] == 3:
            rb = b_rbar[b]
            area = 2.0 * rb * thickness
            inert = (2.0 / 3.0) * rb * rb * rb * thickness
            fn = b_h[b, 0]
            fs = b_h[b, 1]
            m = b_h[b, 2]
            e += 0.5 * (
                fn * fn / (b_kn[b] * area) + fs * fs / (b_ks[b] * area) + m * m / (b_kn[b] * inert)
            )
    return e
