"""Geometry of the AE taps: contact points, reference forces, the links of a tapped contact and
the bodies of discs (pfc-lpbm-and-ae.md §2; docs/ae.md).

A crack's sources are the two *bodies* its bond joined: a free disc, or the whole crystal clump
a seed belongs to (body id: the disc index for a free disc, n_disc + clump index for a clump,
see :func:`body_of`).
"""

import math

import numpy as np
from numba import njit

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
def links_and_ref(s, o, P, WC, B):
    """The links of s and o (as :func:`find_links`) and the total force (fx, fy) [N] on disc s
    from that contact, in one search.

    ``o >= 0`` is a disc (the listed pair plus every intact bond between them), ``o < 0`` the
    wall ``-1 - o``. A contact that is open gives zero force.  Returns (kp, b, fx, fy).
    """
    kp = -1
    b = -1
    fx = 0.0
    fy = 0.0
    if o >= 0:
        lo = min(s, o)
        hi = max(s, o)
        for k in range(P.ptr[lo], P.ptr[lo + 1]):
            if P.pj[k] == hi:
                kp = k
                fx += P.fx[k]
                fy += P.fy[k]
                break
        for a in range(B.adj_ptr[s], B.adj_ptr[s + 1]):
            bb = B.adj[a]
            if bb < 0:
                bb = -1 - bb
            if B.i[bb] == o or B.j[bb] == o:
                b = bb
                if B.state[bb] == 3:
                    fx += B.fx[bb]
                    fy += B.fy[bb]
        if s == lo:
            return kp, b, -fx, -fy
        return kp, b, fx, fy
    w = -1 - o
    for k in range(WC.ptr[s], WC.ptr[s + 1]):
        if WC.w[k] == w:
            return k, b, WC.fx[k], WC.fy[k]
    return kp, b, fx, fy


@njit(cache=True, inline="always")
def find_links(s, o, P, WC, B):
    """(pair or disc-wall contact index, bond index) linking s and o; -1 where none."""
    kp, b, _fx, _fy = links_and_ref(s, o, P, WC, B)
    return kp, b


@njit(cache=True, inline="always")
def contacts_bound(s, P, WC, B):
    """At least the number of present contacts of disc s (:func:`contacts_of`): its listed
    pairs, bonds and disc-wall pairs."""
    return (P.ptr[s + 1] - P.ptr[s] + P.in_ptr[s + 1] - P.in_ptr[s] + B.adj_ptr[s + 1]
            - B.adj_ptr[s] + WC.ptr[s + 1] - WC.ptr[s])  # fmt: skip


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
def contacts_of(s, D, W, P, WC, B, out, start, write):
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


def body_ids(d, clump):
    """Body ids of discs ``d`` (numpy): the disc index for a free disc, n + clump index for a
    clump member (n = ``clump.shape[0]`` discs); negative ``d`` (walls, -1 - wall) kept."""
    n = clump.shape[0]
    dd = np.asarray(d)
    c = np.where(dd >= 0, clump[np.maximum(dd, 0)], -1)
    return np.where(c >= 0, n + c, dd).astype(np.int64)
