"""Tap groups: the engine-side grouping of cracks that decides how long a body stays tapped
(``output.ae_taps = "event"``, docs/ae.md "How long a body is tapped").
"""

from numba import njit

from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.body_taps import tap_until
from mcsflow.engine.kernels.tap_geometry import body_of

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


@njit(cache=True, inline="always")
def _splice(g, h, b_of, b_next, g_head):
    """Move every body of group h's list (source list or contact ring) to the head of g's."""
    b = g_head[h]
    while b >= 0:
        nxt = b_next[b]
        b_of[b] = g
        b_next[b] = g_head[g]
        g_head[g] = b
        b = nxt


@njit(cache=True)
def _group_merge(T, iv, g, h):
    """Merge live groups g and h (the smaller into the larger); returns the surviving id."""
    if g == h:
        return g
    if T.g_n[h] > T.g_n[g]:
        g, h = h, g
    _splice(g, h, T.b_group, T.b_gnext, T.g_head)
    _splice(g, h, T.b_ring, T.b_rnext, T.g_rhead)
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


@njit(cache=True, inline="always")
def _group_add(T, iv, g, body, b_of, b_next, g_head):
    """Body joins one of group g's lists (``b_of``/``b_next``/``g_head``: the source list or
    the contact-ring list); a body already in another live group's list merges the two.
    Returns g's id after any merge."""
    h = b_of[body]
    if h == g:
        return g
    if h >= 0:
        return _group_merge(T, iv, g, h)
    b_of[body] = g
    b_next[body] = g_head[g]
    g_head[g] = body
    T.g_n[g] += 1
    return g


@njit(cache=True)
def _group_add_member(T, iv, g, body):
    """Body joins group g as a source (merging g with the body's live group); returns g's id."""
    return _group_add(T, iv, g, body, T.b_group, T.b_gnext, T.g_head)


@njit(cache=True)
def _group_add_ring(T, iv, g, body):
    """Body enters group g's contact ring (a body in two live rings merges them)."""
    return _group_add(T, iv, g, body, T.b_ring, T.b_rnext, T.g_rhead)


@njit(cache=True, inline="always")
def _release(head, b_of, b_next):
    """Unlink every body of one list (source list or contact ring) starting at ``head``."""
    b = head
    while b >= 0:
        nxt = b_next[b]
        b_of[b] = -1
        b_next[b] = -1
        b = nxt


@njit(cache=True)
def groups_expire(T, iv, step):
    """Remove the groups no crack of ``step`` can join (nominal end < step); their bodies keep
    their tap ends."""
    for g in range(iv[L.IV_NGROUP] - 1, -1, -1):
        if T.g_end[g] >= step:
            continue
        _release(T.g_head[g], T.b_group, T.b_gnext)
        _release(T.g_rhead[g], T.b_ring, T.b_rnext)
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
def _group_push(T, iv, g, step):
    """Extend the taps of every source body of g to min(g_tap, its latest crack + W_max)."""
    wmax = iv[L.IV_WMAX]
    b = T.g_head[g]
    while b >= 0:
        u = min(T.g_tap[g], T.b_last[b] + wmax)
        if u >= step:
            tap_until(b, u, T, iv)
        b = T.b_gnext[b]


@njit(cache=True)
def join_group(T, iv, fp, bond, bi, bj, e0, e1, cx, cy, step, D, n):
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
def groups_settle(T, iv, fp, D, r0, r1, step):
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
