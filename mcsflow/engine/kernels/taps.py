"""Crack events and AE taps (pfc-lpbm-and-ae.md §2, docs/store-layout.md `cracks`, `ae_taps`,
`ae_body_taps`).

A crack's sources are the two *bodies* its bond joined: a free disc, or the whole crystal clump
a seed belongs to (body id: the disc index for a free disc, n_disc + clump index for a clump,
see :func:`body_of`).  When bonds break in a step the crack pass (serial, breaks are rare)

* writes one crack row per broken bond;
* opens one *break entry* per contact of every member disc of both source bodies present just
  before the break (intact bonds, touching pairs, touching walls), with the force on the source
  disc at that moment as reference; after the force pass of the break step each entry writes
  one ``ae_taps`` row (offset 0: the force after the broken bonds are gone, the reference, the
  contact point) and is dropped (:func:`write_taps`).  These rows are the crack's contact ring
  and the reference of eq 17;
* taps both source bodies: a body-tap slot per body, kept until W_max steps after the body's
  latest crack.  Every step from its opening (the break step) each slot writes one
  ``ae_body_taps`` row (:func:`write_body_taps`): the sum S of the forces the body exerts on
  every present contact of its member discs and their first moment T_ij = Σ F_i (c_j - o_j)
  about the body centre o (contacts inside a clump excluded).  Contacts made after the break
  (a closing gap, a new wall contact) are in the sums from the step they touch; nothing has
  to look for them.
"""

import math

import numpy as np
from numba import njit

from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.contact_wall import closest_on_segment


@njit(cache=True, inline="always")
def pair_point(lo, hi, d_x, d_y, d_r):
    """Contact point c = x_lo + (R_lo + g/2) n [m] of discs lo < hi (gap g, n from lo to hi)."""
    dx = d_x[hi] - d_x[lo]
    dy = d_y[hi] - d_y[lo]
    d = math.sqrt(dx * dx + dy * dy)
    a = (d_r[lo] + 0.5 * (d - d_r[lo] - d_r[hi])) / d
    return d_x[lo] + a * dx, d_y[lo] + a * dy


@njit(cache=True, inline="always")
def wall_point(s, w, d_x, d_y, d_r, w_x0, w_y0, w_x1, w_y1):
    """Contact point [m] of disc s with wall w: R − overlap/2 from the centre toward the wall."""
    qx, qy = closest_on_segment(d_x[s], d_y[s], w_x0[w], w_y0[w], w_x1[w], w_y1[w])
    dx = qx - d_x[s]
    dy = qy - d_y[s]
    dist = math.sqrt(dx * dx + dy * dy)
    ov = d_r[s] - dist
    a = (d_r[s] - 0.5 * ov) / dist if dist > 0.0 else 0.0
    return d_x[s] + a * dx, d_y[s] + a * dy


@njit(cache=True, inline="always")
def ref_force(s, o, P, WC, B):
    """Total force (fx, fy) [N] on disc s from its contact with o, found by search.

    ``o >= 0`` is a disc (the listed pair plus every intact bond between them), ``o < 0`` the
    wall ``-1 - o``. A contact that is open gives zero force.
    """
    fx = 0.0
    fy = 0.0
    if o >= 0:
        lo = min(s, o)
        hi = max(s, o)
        for k in range(P.ptr[lo], P.ptr[lo + 1]):
            if P.pj[k] == hi:
                fx += P.fx[k]
                fy += P.fy[k]
                break
        for a in range(B.adj_ptr[s], B.adj_ptr[s + 1]):
            b = B.adj[a]
            if b < 0:
                b = -1 - b
            if B.state[b] == 3 and (B.i[b] == o or B.j[b] == o):
                fx += B.fx[b]
                fy += B.fy[b]
        if s == lo:
            return -fx, -fy
        return fx, fy
    w = -1 - o
    for k in range(WC.ptr[s], WC.ptr[s + 1]):
        if WC.w[k] == w:
            return WC.fx[k], WC.fy[k]
    return fx, fy


@njit(cache=True, inline="always")
def find_links(s, o, P, WC, B):
    """(pair or disc-wall contact index, bond index) linking s and o; -1 where none."""
    kp = -1
    b = -1
    if o >= 0:
        lo = min(s, o)
        hi = max(s, o)
        for k in range(P.ptr[lo], P.ptr[lo + 1]):
            if P.pj[k] == hi:
                kp = k
                break
        for a in range(B.adj_ptr[s], B.adj_ptr[s + 1]):
            bb = B.adj[a]
            if bb < 0:
                bb = -1 - bb
            if B.i[bb] == o or B.j[bb] == o:
                b = bb
    else:
        w = -1 - o
        for k in range(WC.ptr[s], WC.ptr[s + 1]):
            if WC.w[k] == w:
                kp = k
                break
    return kp, b


@njit(cache=True, inline="always")
def contact_on_linked(s, o, kp, b, d_x, d_y, d_r, p_fx, p_fy, wc_fx, wc_fy, w_x0, w_y0, w_x1,
                      w_y1, b_state, b_fx, b_fy):  # fmt: skip
    """Force (fx, fy) [N] on disc s from its contact with o and the contact point (cx, cy) [m].

    ``kp`` / ``b``: the pair or disc-wall contact row and the bond linking them (-1 where none,
    see :func:`find_links`); ``o >= 0`` is a disc, ``o < 0`` the wall ``-1 - o``. An open
    contact gives zero force (and the point between the surfaces).
    """
    fx = 0.0
    fy = 0.0
    if o >= 0:
        lo = min(s, o)
        hi = max(s, o)
        if kp >= 0:
            fx += p_fx[kp]
            fy += p_fy[kp]
        if b >= 0 and b_state[b] == 3:
            fx += b_fx[b]
            fy += b_fy[b]
        if s == lo:
            fx = -fx
            fy = -fy
        cx, cy = pair_point(lo, hi, d_x, d_y, d_r)
        return fx, fy, cx, cy
    if kp >= 0:
        fx = wc_fx[kp]
        fy = wc_fy[kp]
    cx, cy = wall_point(s, -1 - o, d_x, d_y, d_r, w_x0, w_y0, w_x1, w_y1)
    return fx, fy, cx, cy


@njit(cache=True)
def relink_taps(P, WC, B, T, iv):
    """After a neighbour rebuild: refresh the pair indices of the active tap entries."""
    for e in range(iv[5]):
        kp, b = find_links(T.a_source[e], T.a_other[e], P, WC, B)
        T.a_pair[e] = kp
        T.a_bond[e] = b


@njit(cache=True, inline="always")
def body_of(d, clump, n):
    """Body id of disc d: d for a free disc, n + clump index for a clump member (n discs)."""
    c = clump[d]
    return d if c < 0 else n + c


@njit(cache=True, inline="always")
def _wall_touch(s, w, D, W):
    """Disc s touches wall w (active, centre closer than its radius): the wall-contact test."""
    if W.active[w] == 0:
        return False
    qx, qy = closest_on_segment(D.x[s], D.y[s], W.x0[w], W.y0[w], W.x1[w], W.y1[w])
    dx = qx - D.x[s]
    dy = qy - D.y[s]
    d2 = dx * dx + dy * dy
    return d2 < D.r[s] * D.r[s] and d2 != 0.0


@njit(cache=True, inline="always")
def _same_body(s, o, clump):
    return o >= 0 and clump[s] >= 0 and clump[o] == clump[s]


@njit(cache=True)
def _contacts_of(s, D, W, P, WC, B, out, start, write):
    """Enumerate the present contacts of disc s (others: disc ids, or -1 - wall).

    Intact bonds, touching disc pairs (one contact per pair: a bonded pair once) and touching
    walls; discs of s's own clump are not contacts.
    """
    cnt = 0
    for a in range(B.adj_ptr[s], B.adj_ptr[s + 1]):
        b = B.adj[a]
        if b < 0:
            b = -1 - b
        if B.state[b] == 3:
            o = B.j[b] if B.i[b] == s else B.i[b]
            if _same_body(s, o, D.clump):
                continue
            if write:
                out[start + cnt] = o
            cnt += 1
    for side in range(2):
        if side == 0:
            ka = P.ptr[s]
            kb = P.ptr[s + 1]
        else:
            ka = P.in_ptr[s]
            kb = P.in_ptr[s + 1]
        for a in range(ka, kb):
            k = a if side == 0 else P.in_idx[a]
            o = P.pj[k] if side == 0 else P.pi[k]
            dx = D.x[o] - D.x[s]
            dy = D.y[o] - D.y[s]
            rs = D.r[o] + D.r[s]
            if dx * dx + dy * dy >= rs * rs or _same_body(s, o, D.clump):
                continue
            dup = False
            for a2 in range(B.adj_ptr[s], B.adj_ptr[s + 1]):
                b = B.adj[a2]
                if b < 0:
                    b = -1 - b
                if B.state[b] == 3 and (B.i[b] == o or B.j[b] == o):
                    dup = True
            if dup:
                continue
            if write:
                out[start + cnt] = o
            cnt += 1
    for k in range(WC.ptr[s], WC.ptr[s + 1]):
        if _wall_touch(s, WC.w[k], D, W):
            if write:
                out[start + cnt] = -1 - WC.w[k]
            cnt += 1
    return cnt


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
def _body_count(d, D, C, W, P, WC, B, T):
    """Number of present contacts of every member disc of disc d's body."""
    c = D.clump[d]
    if c < 0:
        return _contacts_of(d, D, W, P, WC, B, T.a_other, 0, False)
    cnt = 0
    for a in range(C.ptr[c], C.ptr[c + 1]):
        cnt += _contacts_of(C.mem[a], D, W, P, WC, B, T.a_other, 0, False)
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
        cnt = _contacts_of(s, D, W, P, WC, B, T.a_other, e0, True)
        for e in range(e0, e0 + cnt):
            fx, fy = ref_force(s, T.a_other[e], P, WC, B)
            kp, bl = find_links(s, T.a_other[e], P, WC, B)
            T.a_pair[e] = kp
            T.a_bond[e] = bl
            T.a_crack[e] = gid
            T.a_source[e] = s
            T.a_step0[e] = step
            T.a_rfx[e] = fx
            T.a_rfy[e] = fy
        iv[5] = e0 + cnt


@njit(cache=True)
def _new_slot(bid, until, T, iv):
    """A body-tap slot for body ``bid``, inserted so that the slots stay in body order (the
    rows of a step are then written in body order: nothing to sort when they are collected)."""
    k = iv[L.IV_NSLOT]
    while k > 0 and T.s_body[k - 1] > bid:
        T.s_body[k] = T.s_body[k - 1]
        T.s_until[k] = T.s_until[k - 1]
        T.b_slot[T.s_body[k]] = k
        k -= 1
    T.s_body[k] = bid
    T.s_until[k] = until
    T.b_slot[bid] = k
    iv[L.IV_NSLOT] += 1


@njit(cache=True)
def open_body_tap(bid, step, T, iv):
    """Tap body ``bid`` from ``step`` to ``step`` + W_max (a slot; an open one is extended)."""
    k = T.b_slot[bid]
    if k < 0:
        _new_slot(bid, step + iv[L.IV_WMAX], T, iv)
    else:
        T.s_until[k] = step + iv[L.IV_WMAX]


# ----------------------------------------------------------------------- tap groups
# With iv[IV_TAP_RULE] = TAP_EVENT a body is tapped only as long as an AE event of the [ae]
# rule can need it.  The cracks are grouped as the analysis clusters them, but more coarsely
# (docs/ae.md "How long a body is tapped"): a crack joins every *live* group (nominal end
# max(step + d) >= this step) that the rule would let it join, and those groups merge.  A group
# holds its source bodies (list b_group/b_gnext), the bodies of its cracks' contact rings
# (b_ring/b_rnext; a body in the rings of two live groups merges them), the bounding box of its
# crack points and its largest source radius; its bodies are tapped until
# min(g_tap, latest crack of the body + W_max), g_tap = max over its cracks of step + k_tap.
# Group ids are dense (0..iv[IV_NGROUP]-1): removing one moves the last into its place.


@njit(cache=True)
def _group_relabel(T, g, new):
    """Point the member and ring lists of group g at id ``new``."""
    b = T.g_head[g]
    while b >= 0:
        T.b_group[b] = new
        b = T.b_gnext[b]
    b = T.g_rhead[g]
    while b >= 0:
        T.b_ring[b] = new
        b = T.b_rnext[b]


@njit(cache=True)
def _group_copy(T, src, dst):
    T.g_head[dst] = T.g_head[src]
    T.g_rhead[dst] = T.g_rhead[src]
    T.g_n[dst] = T.g_n[src]
    T.g_end[dst] = T.g_end[src]
    T.g_tap[dst] = T.g_tap[src]
    T.g_x0[dst] = T.g_x0[src]
    T.g_y0[dst] = T.g_y0[src]
    T.g_x1[dst] = T.g_x1[src]
    T.g_y1[dst] = T.g_y1[src]
    T.g_rad[dst] = T.g_rad[src]


@njit(cache=True)
def _group_remove(T, iv, g):
    """Drop group id g (its lists already emptied or moved); the last group takes its id."""
    last = iv[L.IV_NGROUP] - 1
    if g != last:
        _group_copy(T, last, g)
        _group_relabel(T, g, g)
    iv[L.IV_NGROUP] = last


@njit(cache=True)
def _group_new(T, iv, step, x, y, rad, end, tap):
    g = iv[L.IV_NGROUP]
    iv[L.IV_NGROUP] = g + 1
    T.g_head[g] = -1
    T.g_rhead[g] = -1
    T.g_n[g] = 0
    T.g_end[g] = end
    T.g_tap[g] = tap
    T.g_x0[g] = x
    T.g_x1[g] = x
    T.g_y0[g] = y
    T.g_y1[g] = y
    T.g_rad[g] = rad
    return g


@njit(cache=True)
def _group_merge(T, iv, g, h):
    """Merge live groups g and h (the smaller into the larger); returns the surviving id."""
    if g == h:
        return g
    if T.g_n[h] > T.g_n[g]:
        g, h = h, g
    b = T.g_head[h]
    while b >= 0:
        nxt = T.b_gnext[b]
        T.b_group[b] = g
        T.b_gnext[b] = T.g_head[g]
        T.g_head[g] = b
        b = nxt
    b = T.g_rhead[h]
    while b >= 0:
        nxt = T.b_rnext[b]
        T.b_ring[b] = g
        T.b_rnext[b] = T.g_rhead[g]
        T.g_rhead[g] = b
        b = nxt
    T.g_n[g] += T.g_n[h]
    T.g_end[g] = max(T.g_end[g], T.g_end[h])
    T.g_tap[g] = max(T.g_tap[g], T.g_tap[h])
    T.g_x0[g] = min(T.g_x0[g], T.g_x0[h])
    T.g_y0[g] = min(T.g_y0[g], T.g_y0[h])
    T.g_x1[g] = max(T.g_x1[g], T.g_x1[h])
    T.g_y1[g] = max(T.g_y1[g], T.g_y1[h])
    T.g_rad[g] = max(T.g_rad[g], T.g_rad[h])
    T.g_head[h] = -1
    T.g_rhead[h] = -1
    last = iv[L.IV_NGROUP] - 1
    _group_remove(T, iv, h)
    return h if g == last else g


@njit(cache=True)
def _group_add_member(T, iv, g, body):
    """Body joins group g as a source (merging g with the body's live group); returns g's id."""
    h = T.b_group[body]
    if h == g:
        return g
    if h >= 0:
        return _group_merge(T, iv, g, h)
    T.b_group[body] = g
    T.b_gnext[body] = T.g_head[g]
    T.g_head[g] = body
    T.g_n[g] += 1
    return g


@njit(cache=True)
def _group_add_ring(T, iv, g, body):
    """Body enters group g's contact ring (a body in two live rings merges them)."""
    h = T.b_ring[body]
    if h == g:
        return g
    if h >= 0:
        return _group_merge(T, iv, g, h)
    T.b_ring[body] = g
    T.b_rnext[body] = T.g_rhead[g]
    T.g_rhead[g] = body
    T.g_n[g] += 1
    return g


@njit(cache=True)
def _groups_expire(T, iv, step):
    """Remove the groups no crack of ``step`` can join (nominal end < step); their bodies keep
    their tap ends."""
    for g in range(iv[L.IV_NGROUP] - 1, -1, -1):
        if T.g_end[g] >= step:
            continue
        b = T.g_head[g]
        while b >= 0:
            nxt = T.b_gnext[b]
            T.b_group[b] = -1
            T.b_gnext[b] = -1
            b = nxt
        b = T.g_rhead[g]
        while b >= 0:
            nxt = T.b_rnext[b]
            T.b_ring[b] = -1
            T.b_rnext[b] = -1
            b = nxt
        T.g_head[g] = -1
        T.g_rhead[g] = -1
        _group_remove(T, iv, g)


@njit(cache=True, inline="always")
def _box_near(T, g, x, y, r):
    """Point (x, y) within r of group g's box of crack points (holds its event centres)."""
    dx = max(T.g_x0[g] - x, 0.0, x - T.g_x1[g])
    dy = max(T.g_y0[g] - y, 0.0, y - T.g_y1[g])
    return dx * dx + dy * dy <= r * r


@njit(cache=True)
def _group_distance(T, iv, g, x, y, rad, radii):
    """Merge into g every live group whose box lies within radii × max(rad, its radius) of
    (x, y); returns g's id and whether anything merged."""
    merged = False
    again = True
    while again:
        again = False
        for h in range(iv[L.IV_NGROUP]):
            if h != g and _box_near(T, h, x, y, radii * max(rad, T.g_rad[h])):
                g = _group_merge(T, iv, g, h)
                merged = True
                again = True
                break
    return g, merged


@njit(cache=True)
def _tap_until(bid, until, T, iv):
    """Tap body ``bid`` through step ``until`` (a slot; an open one is only extended)."""
    k = T.b_slot[bid]
    if k < 0:
        _new_slot(bid, until, T, iv)
    elif until > T.s_until[k]:
        T.s_until[k] = until


@njit(cache=True)
def _group_push(T, iv, g, step):
    """Extend the taps of every source body of g to min(g_tap, its latest crack + W_max)."""
    wmax = iv[L.IV_WMAX]
    b = T.g_head[g]
    while b >= 0:
        u = min(T.g_tap[g], T.b_last[b] + wmax)
        if u >= step:
            _tap_until(b, u, T, iv)
        b = T.b_gnext[b]


@njit(cache=True)
def _join_group(T, iv, fp, bond, bi, bj, e0, e1, cx, cy, step, D, n):
    """Group the crack of ``bond`` (bodies bi, bj; break entries [e0, e1)) and extend its
    group's taps (IV_TAP_RULE = TAP_EVENT)."""
    wmax = iv[L.IV_WMAX]
    if bond < T.k_dur.shape[0]:
        dur = T.k_dur[bond]
        tap = T.k_tap[bond]
        rad = T.k_rad[bond]
    else:  # no window known for this bond: W_max, as the fixed rule
        dur = wmax
        tap = wmax
        rad = 0.0
    rule = iv[L.IV_TAP_CLUSTER]
    g = _group_new(T, iv, step, cx, cy, rad, step + dur, step + max(tap, dur))
    g = _group_add_member(T, iv, g, bi)
    g = _group_add_member(T, iv, g, bj)
    if rule >= 1:
        for body in (bi, bj):  # a new source body in the ring of a live group
            h = T.b_ring[body]
            if h >= 0:
                g = _group_merge(T, iv, g, h)
        for e in range(e0, e1):
            o = T.a_other[e]
            if o < 0:
                continue
            ob = body_of(o, D.clump, n)
            h = T.b_group[ob]  # a source body of a live group in this crack's ring
            if h >= 0:
                g = _group_merge(T, iv, g, h)
            g = _group_add_ring(T, iv, g, ob)
    if rule == 2:
        g, _ = _group_distance(T, iv, g, cx, cy, rad, fp[L.FP_TAP_RADII])
    T.b_last[bi] = step
    T.b_last[bj] = step
    _group_push(T, iv, g, step)


@njit(cache=True)
def _groups_settle(T, iv, fp, D, r0, r1, step):
    """Distance rule, cracks of one step (crack rows r0..r1): merge until no crack point lies
    near another live group's box (an event's centre can move onto a later group of the step)."""
    n = D.x.shape[0]
    again = True
    while again:
        again = False
        for r in range(r0, r1):
            bond = T.c_bond[r]
            rad = T.k_rad[bond] if bond < T.k_rad.shape[0] else 0.0
            g = T.b_group[body_of(T.c_i[r], D.clump, n)]
            if g < 0:
                continue
            g, merged = _group_distance(T, iv, g, T.c_x[r], T.c_y[r], rad, fp[L.FP_TAP_RADII])
            if merged:
                _group_push(T, iv, g, step)
                again = True


@njit(cache=True)
def process_cracks(D, C, W, P, WC, B, T, iv, fp, nb, nchunk, chunk_breaks, step, p):
    """Record the cracks of this step, open their break entries and body taps; remove the
    broken bonds.

    Break entries: every contact of every member disc of both source bodies (a crystal: all
    its seeds), sorted by (crack, source, other).  Body taps: a slot per source body, open
    until W_max steps after this step (:func:`open_body_tap`).  Returns 0, or the capacity
    needed (> 0) when the crack, entry or body-tap row buffers are too small (``iv[IV_NEED]``
    for cracks/entries, ``iv[IV_NEED_U]`` for body-tap rows; nothing modified then: the step's
    force part can be redone exactly).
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
                    need += _body_count(B.i[b], D, C, W, P, WC, B, T)
                    if body_of(B.j[b], D.clump, n) != body_of(B.i[b], D.clump, n):
                        need += _body_count(B.j[b], D, C, W, P, WC, B, T)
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
        _groups_expire(T, iv, step)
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
                    _join_group(T, iv, fp, b, bi, bj, e0, e1, cx, cy, step, D, n)
                else:
                    open_body_tap(body_of(i, D.clump, n), step, T, iv)
                    open_body_tap(body_of(j, D.clump, n), step, T, iv)
    if grouped and iv[L.IV_TAP_CLUSTER] == 2 and iv[3] - r0 > 1:
        _groups_settle(T, iv, fp, D, r0, iv[3], step)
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


@njit(cache=True, inline="always")
def _add_moment(sx, sy, txx, txy, tyx, tyy, fx, fy, rx, ry):
    """A contact force (fx, fy) [N] at arm (rx, ry) [m] added to the force sum S and the first
    moment T_ij = Σ F_i r_j of a body."""
    return sx + fx, sy + fy, txx + fx * rx, txy + fx * ry, tyx + fy * rx, tyy + fy * ry


@njit(cache=True)
def _body_rows(D, C, W, P, WC, B, T, nslot, base, step):
    """One body-tap row per slot (see :func:`write_body_taps`), each body summed in a fixed
    order (its member discs; per disc: pairs where it is first, pairs where it is second,
    bonds, walls).  Serial: on a loaded machine one more parallel region per step cost far more
    wall time (waiting for a descheduled worker) than the sums themselves."""
    n = D.x.shape[0]
    d_x = D.x
    d_y = D.y
    d_r = D.r
    d_clump = D.clump
    c_x = C.x
    c_y = C.y
    c_ptr = C.ptr
    c_mem = C.mem
    p_ptr = P.ptr
    p_pj = P.pj
    p_pi = P.pi
    p_in_ptr = P.in_ptr
    p_in_idx = P.in_idx
    p_fx = P.fx
    p_fy = P.fy
    wc_ptr = WC.ptr
    wc_w = WC.w
    wc_fx = WC.fx
    wc_fy = WC.fy
    w_x0 = W.x0
    w_y0 = W.y0
    w_x1 = W.x1
    w_y1 = W.y1
    b_i = B.i
    b_j = B.j
    b_state = B.state
    b_fx = B.fx
    b_fy = B.fy
    b_adj_ptr = B.adj_ptr
    b_adj = B.adj
    s_body = T.s_body
    u_step = T.u_step
    u_body = T.u_body
    u_fx = T.u_fx
    u_fy = T.u_fy
    u_mxx = T.u_mxx
    u_mxy = T.u_mxy
    u_myx = T.u_myx
    u_myy = T.u_myy
    u_x = T.u_x
    u_y = T.u_y
    u_nc = T.u_nc
    for k in range(nslot):
        bid = s_body[k]
        if bid < n:
            cl = -1
            a0 = 0
            a1 = 1
            ox = d_x[bid]
            oy = d_y[bid]
        else:
            cl = bid - n
            a0 = c_ptr[cl]
            a1 = c_ptr[cl + 1]
            ox = c_x[cl]
            oy = c_y[cl]
        # force on the member disc from each contact, then minus (exerted) at the end
        sx = 0.0
        sy = 0.0
        txx = 0.0
        txy = 0.0
        tyx = 0.0
        tyy = 0.0
        cnt = 0
        for a in range(a0, a1):
            s = bid if cl < 0 else c_mem[a]
            for side in range(2):
                ka = p_ptr[s] if side == 0 else p_in_ptr[s]
                kb = p_ptr[s + 1] if side == 0 else p_in_ptr[s + 1]
                for q in range(ka, kb):
                    kk = q if side == 0 else p_in_idx[q]
                    fx = p_fx[kk]
                    fy = p_fy[kk]
                    if fx == 0.0 and fy == 0.0:
                        continue
                    o = p_pj[kk] if side == 0 else p_pi[kk]
                    if cl >= 0 and d_clump[o] == cl:
                        continue
                    if side == 0:  # the kernels store a pair's force on its second disc
                        fx = -fx
                        fy = -fy
                    cx, cy = pair_point(min(s, o), max(s, o), d_x, d_y, d_r)
                    sx, sy, txx, txy, tyx, tyy = _add_moment(
                        sx, sy, txx, txy, tyx, tyy, fx, fy, cx - ox, cy - oy
                    )
                    cnt += 1
            for q in range(b_adj_ptr[s], b_adj_ptr[s + 1]):
                bb = b_adj[q]
                first = bb >= 0  # s is the bond's first disc
                if not first:
                    bb = -1 - bb
                if b_state[bb] != 3:
                    continue
                o = b_j[bb] if first else b_i[bb]
                if cl >= 0 and d_clump[o] == cl:
                    continue
                fx = b_fx[bb]
                fy = b_fy[bb]
                if first:
                    fx = -fx
                    fy = -fy
                dx = d_x[o] - d_x[s]
                dy = d_y[o] - d_y[s]
                rr = d_r[o] + d_r[s]
                if dx * dx + dy * dy >= rr * rr:
                    cnt += 1  # a bonded pair apart (in contact: counted with its linear part)
                cx, cy = pair_point(min(s, o), max(s, o), d_x, d_y, d_r)
                sx, sy, txx, txy, tyx, tyy = _add_moment(
                    sx, sy, txx, txy, tyx, tyy, fx, fy, cx - ox, cy - oy
                )
            for q in range(wc_ptr[s], wc_ptr[s + 1]):
                fx = wc_fx[q]
                fy = wc_fy[q]
                if fx == 0.0 and fy == 0.0:
                    continue
                cx, cy = wall_point(s, wc_w[q], d_x, d_y, d_r, w_x0, w_y0, w_x1, w_y1)
                sx, sy, txx, txy, tyx, tyy = _add_moment(
                    sx, sy, txx, txy, tyx, tyy, fx, fy, cx - ox, cy - oy
                )
                cnt += 1
        r = base + k
        u_step[r] = step
        u_body[r] = bid
        u_fx[r] = -sx
        u_fy[r] = -sy
        u_mxx[r] = -txx
        u_mxy[r] = -txy
        u_myx[r] = -tyx
        u_myy[r] = -tyy
        u_x[r] = ox
        u_y[r] = oy
        u_nc[r] = cnt


@njit(cache=True)
def write_body_taps(D, C, W, P, WC, B, T, iv, step):
    """One ``ae_body_taps`` row per tapped body at this step; close the slots that reached
    their end (W_max steps after the body's latest crack).

    Row: the sums over every present contact of the body's member discs (contacts inside a
    clump excluded) of the force F the body exerts [N] and of F_i (c_j - o_j) [N m], c the
    contact point, o the body centre (disc centre, or clump centre) at this step.  The caller
    guarantees room for ``iv[IV_NSLOT]`` rows (see ``process_cracks`` and the pre-step check).
    """
    nslot = iv[L.IV_NSLOT]
    if nslot == 0:
        return
    base = iv[L.IV_NBTAP]
    _body_rows(D, C, W, P, WC, B, T, nslot, base, step)
    iv[L.IV_NBTAP] = base + nslot
    k = 0
    for e in range(nslot):
        bid = T.s_body[e]
        if T.s_until[e] > step:
            T.s_body[k] = bid
            T.s_until[k] = T.s_until[e]
            T.b_slot[bid] = k
            k += 1
        else:
            T.b_slot[bid] = -1
    iv[L.IV_NSLOT] = k


def body_ids(d, clump):
    """Body ids of discs ``d`` (numpy): the disc index for a free disc, n + clump index for a
    clump member (n = ``clump.shape[0]`` discs); negative ``d`` (walls, -1 - wall) kept."""
    n = clump.shape[0]
    dd = np.asarray(d)
    c = np.where(dd >= 0, clump[np.maximum(dd, 0)], -1)
    return np.where(c >= 0, n + c, dd).astype(np.int64)
