"""Crack events and AE break taps (pfc-lpbm-and-ae.md §2, docs/store-layout.md `cracks`,
`ae_taps`).

When bonds break in a step the crack pass (serial, breaks are rare)

* writes one crack row per broken bond;
* opens one *break entry* per contact of every member disc of both source bodies present just
  before the break (intact bonds, touching pairs, touching walls), with the force on the source
  disc at that moment as reference; after the force pass of the break step each entry writes
  one ``ae_taps`` row (offset 0: the force after the broken bonds are gone, the reference, the
  contact point) and is dropped (:func:`write_taps`).  These rows are the crack's contact ring
  and the reference of eq 17;
* taps both source bodies (``body_taps``: one ``ae_body_taps`` row per body and step), as long
  as the tap rule says (``tap_groups`` for the ``event`` rule, else W_max after the body's
  latest crack).

The geometry the rows share (contact points, reference forces, body ids) is in
``tap_geometry``.
"""

from numba import njit

from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.body_taps import open_body_tap
from mcsflow.engine.kernels.tap_geometry import (
    body_of,
    contact_on_linked,
    contacts_bound,
    contacts_of,
    links_and_ref,
    pair_point,
)
from mcsflow.engine.kernels.tap_groups import groups_expire, groups_settle, join_group


@njit(cache=True, inline="always")
def _key_less(c1, s1, o1, c2, s2, o2):
    if c1 != c2:
        return c1 < c2
    if s1 != s2:
        return s1 < s2
    return o1 < o2


@njit(cache=True, inline="always")
def _swap_entries(T, a, b):
    T.a_crack[a], T.a_crack[b] = T.a_crack[b], T.a_crack[a]
    T.a_source[a], T.a_source[b] = T.a_source[b], T.a_source[a]
    T.a_other[a], T.a_other[b] = T.a_other[b], T.a_other[a]
    T.a_step0[a], T.a_step0[b] = T.a_step0[b], T.a_step0[a]
    T.a_pair[a], T.a_pair[b] = T.a_pair[b], T.a_pair[a]
    T.a_bond[a], T.a_bond[b] = T.a_bond[b], T.a_bond[a]
    T.a_rfx[a], T.a_rfx[b] = T.a_rfx[b], T.a_rfx[a]
    T.a_rfy[a], T.a_rfy[b] = T.a_rfy[b], T.a_rfy[a]


@njit(cache=True)
def _sort_tail(T, lo, hi):
    """Insertion sort of entries [lo, hi) by key, given [0, lo) sorted (few new entries)."""
    for e in range(lo, hi):
        k = e
        while k > 0 and _key_less(
            T.a_crack[k], T.a_source[k], T.a_other[k],
            T.a_crack[k - 1], T.a_source[k - 1], T.a_other[k - 1],
        ):  # fmt: skip
            _swap_entries(T, k, k - 1)
            k -= 1


@njit(cache=True)
def _body_bound(d, D, C, P, WC, B):
    """At least the number of present contacts of every member disc of disc d's body (its
    listed pairs, bonds and wall pairs: room for its break entries, without the search)."""
    c = D.clump[d]
    if c < 0:
        return contacts_bound(d, P, WC, B)
    cnt = 0
    for a in range(C.ptr[c], C.ptr[c + 1]):
        cnt += contacts_bound(C.mem[a], P, WC, B)
    return cnt


@njit(cache=True)
def _open_body(d, gid, step, D, C, W, P, WC, B, T, iv):
    """Open the tap entries of every contact of every member disc of disc d's body."""
    c = D.clump[d]
    a0 = C.ptr[c] if c >= 0 else 0
    a1 = C.ptr[c + 1] if c >= 0 else 1
    for a in range(a0, a1):
        s = C.mem[a] if c >= 0 else d
        e0 = iv[5]
        cnt = contacts_of(s, D, W, P, WC, B, T.a_other, e0, True)
        for e in range(e0, e0 + cnt):
            kp, bl, fx, fy = links_and_ref(s, T.a_other[e], P, WC, B)
            T.a_pair[e] = kp
            T.a_bond[e] = bl
            T.a_crack[e] = gid
            T.a_source[e] = s
            T.a_step0[e] = step
            T.a_rfx[e] = fx
            T.a_rfy[e] = fy
        iv[5] = e0 + cnt


@njit(cache=True)
def process_cracks(D, C, W, P, WC, B, T, iv, fp, nb, nchunk, chunk_breaks, step, p):
    """Record the cracks of this step, open their break entries and body taps; remove the
    broken bonds.

    Break entries: every contact of every member disc of both source bodies (a crystal: all
    its seeds), sorted by (crack, source, other).  Body taps: a slot per source body, open
    until W_max steps after this step (:func:`open_body_tap`).  Returns 0, or the capacity
    needed (> 0; for the entries a bound: every listed pair, bond and wall pair of the source
    bodies) when the crack, entry or body-tap row buffers are too small (``iv[IV_NEED]``
    for cracks/entries, ``iv[IV_NEED_U]`` for body-tap rows; nothing modified then: after the
    buffers grow, the step resumes here, its force pass not run again, see ``IV_PHASE``).
    """
    taps_on = iv[14] == 1
    n = D.x.shape[0]
    q = 1 - p
    ncr = 0
    need = 0
    for c in range(nchunk):
        if chunk_breaks[c] == 0:
            continue
        for b in range(c * nb // nchunk, (c + 1) * nb // nchunk):
            if B.brk[b] != 0:
                ncr += 1
                if taps_on:
                    need += _body_bound(B.i[b], D, C, P, WC, B)
                    if body_of(B.j[b], D.clump, n) != body_of(B.i[b], D.clump, n):
                        need += _body_bound(B.j[b], D, C, P, WC, B)
    cap_c = T.c_step.shape[0]
    cap_a = T.a_crack.shape[0]
    # body-tap rows of this step: every open slot plus (at most) two new ones per crack
    need_u = iv[L.IV_NBTAP] + iv[L.IV_NSLOT] + 2 * ncr if taps_on else 0
    if iv[3] + ncr > cap_c or iv[5] + need > cap_a or need_u > T.u_step.shape[0]:
        iv[13] = max(iv[3] + ncr, iv[5] + need)
        iv[L.IV_NEED_U] = need_u
        return max(iv[13], 1)
    grouped = taps_on and iv[L.IV_TAP_RULE] == L.TAP_EVENT
    if grouped and ncr > 0:
        groups_expire(T, iv, step)
    r0 = iv[3]
    for c in range(nchunk):
        if chunk_breaks[c] == 0:
            continue
        for b in range(c * nb // nchunk, (c + 1) * nb // nchunk):
            if B.brk[b] == 0:
                continue
            i = B.i[b]
            j = B.j[b]
            r = iv[3]
            gid = iv[6]
            T.c_step[r] = step
            T.c_bond[r] = b
            T.c_i[r] = i
            T.c_j[r] = j
            T.c_mode[r] = B.brk[b]
            cx, cy = pair_point(i, j, D.x, D.y, D.r)
            T.c_x[r] = cx
            T.c_y[r] = cy
            T.c_fn[r] = B.fn[q, b]
            T.c_fs[r] = B.fs[q, b]
            T.c_m[r] = B.m[q, b]
            iv[3] = r + 1
            iv[6] = gid + 1
            if taps_on:
                e0 = iv[5]
                _open_body(i, gid, step, D, C, W, P, WC, B, T, iv)
                if body_of(j, D.clump, n) != body_of(i, D.clump, n):
                    _open_body(j, gid, step, D, C, W, P, WC, B, T, iv)
                e1 = iv[5]
                _sort_tail(T, e0, e1)
                if grouped:
                    bi = body_of(i, D.clump, n)
                    bj = body_of(j, D.clump, n)
                    join_group(T, iv, fp, b, bi, bj, e0, e1, cx, cy, step, D, n)
                else:
                    open_body_tap(body_of(i, D.clump, n), step, T, iv)
                    open_body_tap(body_of(j, D.clump, n), step, T, iv)
    if grouped and iv[L.IV_TAP_CLUSTER] == 2 and iv[3] - r0 > 1:
        groups_settle(T, iv, fp, D, r0, iv[3], step)
    # remove the broken bonds (force, moment and stiffness at once)
    for c in range(nchunk):
        if chunk_breaks[c] == 0:
            continue
        for b in range(c * nb // nchunk, (c + 1) * nb // nchunk):
            if B.brk[b] != 0:
                B.state[b] = B.brk[b]
                B.brk[b] = 0
                B.fn[q, b] = 0.0
                B.fs[q, b] = 0.0
                B.m[q, b] = 0.0
                B.fx[b] = 0.0
                B.fy[b] = 0.0
                B.ti[b] = 0.0
                B.tj[b] = 0.0
    return 0


def bond_strain_energy(fn, fs, m, kn, ks, rbar, thickness=1.0):
    """Strain energy [J] of a linear parallel bond: ½ (F̄n²/(k̄n Ā) + F̄s²/(k̄s Ā) + M̄²/(k̄n Ī)).

    ``fn, fs`` [N], ``m`` [N m] the bond force and moment, ``kn, ks`` [Pa/m] its stiffnesses,
    ``rbar`` [m] its radius; Ā = 2 R̄ t, Ī = (2/3) R̄³ t (pfc-lpbm-and-ae.md §1; the increments
    of ``contact_pbond``).  numpy arrays or scalars.
    """
    area = 2.0 * rbar * thickness
    inert = (2.0 / 3.0) * rbar**3 * thickness
    return 0.5 * (fn**2 / (kn * area) + fs**2 / (ks * area) + m**2 / (kn * inert))


@njit(cache=True)
def _tap_rows(D, W, P, WC, B, T, nact, base, step):
    # serial: only the break step's contacts (tens of rows)
    d_x = D.x
    d_y = D.y
    d_r = D.r
    p_fx = P.fx
    p_fy = P.fy
    wc_fx = WC.fx
    wc_fy = WC.fy
    w_x0 = W.x0
    w_y0 = W.y0
    w_x1 = W.x1
    w_y1 = W.y1
    b_state = B.state
    b_fx = B.fx
    b_fy = B.fy
    a_crack = T.a_crack
    a_source = T.a_source
    a_other = T.a_other
    a_pair = T.a_pair
    a_bond = T.a_bond
    a_step0 = T.a_step0
    a_rfx = T.a_rfx
    a_rfy = T.a_rfy
    t_crack = T.t_crack
    t_source = T.t_source
    t_other = T.t_other
    t_offset = T.t_offset
    t_fx = T.t_fx
    t_fy = T.t_fy
    t_cx = T.t_cx
    t_cy = T.t_cy
    t_rfx = T.t_rfx
    t_rfy = T.t_rfy
    for e in range(nact):
        s = a_source[e]
        o = a_other[e]
        fx, fy, cx, cy = contact_on_linked(s, o, a_pair[e], a_bond[e], d_x, d_y, d_r, p_fx, p_fy,
                                           wc_fx, wc_fy, w_x0, w_y0, w_x1, w_y1, b_state, b_fx,
                                           b_fy)  # fmt: skip
        r = base + e
        t_crack[r] = a_crack[e]
        t_source[r] = s
        t_other[r] = o
        t_offset[r] = step - a_step0[e]
        t_fx[r] = fx
        t_fy[r] = fy
        t_cx[r] = cx
        t_cy[r] = cy
        t_rfx[r] = a_rfx[e]
        t_rfy[r] = a_rfy[e]


@njit(cache=True)
def write_taps(D, W, P, WC, B, T, iv, step):
    """One ``ae_taps`` row (offset 0) per break entry of this step; then the entries are dropped
    (the later forces of the source bodies are in the body taps)."""
    nact = iv[5]
    if nact == 0:
        return
    base = iv[4]
    _tap_rows(D, W, P, WC, B, T, nact, base, step)
    iv[4] = base + nact
    iv[5] = 0
