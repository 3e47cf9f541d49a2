"""Body taps (docs/store-layout.md `ae_body_taps`): a slot per tapped body, and one row per slot
and step with the sum S of the forces the body exerts on every present contact of its member
discs and their first moment T_ij = Σ F_i (c_j - o_j) about the body centre o (contacts inside
a clump excluded).  Contacts made after the break (a closing gap, a new wall contact) are in
the sums from the step they touch; nothing has to look for them.  How long a slot stays open is
the tap rule's (``tap_groups``; or W_max after the body's latest crack).
"""

from numba import njit

from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.tap_geometry import pair_point, wall_point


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


@njit(cache=True)
def tap_until(bid, until, T, iv):
    """Tap body ``bid`` through step ``until`` (a slot; an open one is only extended)."""
    k = T.b_slot[bid]
    if k < 0:
        _new_slot(bid, until, T, iv)
    elif until > T.s_until[k]:
        T.s_until[k] = until


@njit(cache=True, inline="always")
def _add_moment(sx, sy, txx, txy, tyx, tyy, fx, fy, rx, ry):
    """A contact force (fx, fy) [N] at arm (rx, ry) [m] added to the force sum S and the first
    moment T_ij = Σ F_i r_j of a body."""
    return sx + fx, sy + fy, txx + fx * rx, txy + fx * ry, tyx + fy * rx, tyy + fy * ry


@njit(cache=True, inline="always")
def _rows(lo, hi, base, step, D, C, W, P, WC, B, s_body, u_step, u_body, u_fx, u_fy, u_mxx,
          u_mxy, u_myx, u_myy, u_x, u_y, u_nc):  # fmt: skip
    """Body-tap rows base + k of slots k = lo..hi-1 (see :func:`write_body_taps`), each body
    summed in a fixed order (its member discs; per disc: pairs where it is first, pairs where
    it is second, bonds, walls).  The bundle reads are hoisted here."""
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
    for k in range(lo, hi):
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
def _body_rows(D, C, W, P, WC, B, T, nslot, base, step):
    """Every slot's row, serially: one more parallel region per step costs more wall time
    (waking the worker; on a loaded machine, waiting for a descheduled one) than the sums, on
    the break-heavy bench at load 2 too (docs/ae.md "Cost of the body taps")."""
    _rows(0, nslot, base, step, D, C, W, P, WC, B, T.s_body, T.u_step, T.u_body, T.u_fx,
          T.u_fy, T.u_mxx, T.u_mxy, T.u_myx, T.u_myy, T.u_x, T.u_y, T.u_nc)  # fmt: skip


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


@njit(cache=True)
def rows_in_order(step, body):
    """Rows strictly in (step, body) order (one pass, no temporaries)."""
    for r in range(1, step.shape[0]):
        if step[r] < step[r - 1] or (step[r] == step[r - 1] and body[r] <= body[r - 1]):
            return False
    return True
