"""Clustering of cracks into AE events (Hazzard & Young 2002; pfc-lpbm-and-ae.md section 2).

Cracks are visited in time order.  A crack joins a still-open event, i.e. one whose window end
≥ the crack's step, when the rule says so; otherwise it opens a new event.  The cracks of one
step are first grouped by the same rule applied between them (shared or touching bodies, or
crack points within ``cluster_radii`` × the larger R_max), and each group joins or opens an
event as a whole, so the result does not depend on the row order within a step (a bond
renumbering); groups, and cracks within a step, are taken in the order of their crack points.
A crack's sources are its two *bodies* (a free disc, or the whole crystal clump a seed belongs
to); rules (``ae.cluster``), each including the previous ones:

``shared_disc``
    the crack shares a source body with the event (breaking a bond of one of the event's source
    bodies is the same condition, since both ends of a bond are the crack's source bodies);
``contact``
    or one of the crack's bodies touches one of the event's source bodies (it is the other body
    of a contact tapped for the event, i.e. the crack breaks a bond in the event's contact ring);
``distance``
    or the crack point lies within ``cluster_radii`` × R_max (the larger equivalent radius of
    the crack's own source bodies) of the event centre (mean of the event's crack points so far).

A join adds the crack's source bodies (and their contact partners) to the event and extends its
window end to max(end, step + d) with d the crack's own duration.  When several open events
qualify, the crack joins the one that opened first; events are never merged.  Body ids are only
compared for equality (their values carry no meaning).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

RULES = ("shared_disc", "contact", "distance")


@dataclass(frozen=True, slots=True)
class Clustering:
    """Result of :func:`cluster_cracks`.

    ``event`` (n_crack,) event of each crack row; ``start``/``end`` (n_event,) first crack step
    and window end step; events are numbered in order of their first crack (time order).
    """

    event: IntArray
    start: IntArray
    end: IntArray


def cluster_cracks(
    step: IntArray,
    x: FloatArray,
    y: FloatArray,
    body_i: IntArray,
    body_j: IntArray,
    radius_i: FloatArray,
    radius_j: FloatArray,
    duration: IntArray,
    rule: str,
    cluster_radii: float = 3.0,
    neighbour_ptr: IntArray | None = None,
    neighbour_disc: IntArray | None = None,
) -> Clustering:
    """Group cracks into events; all arrays have shape (n_crack,) in ``cracks`` row order.

    ``body_i``/``body_j`` are the source bodies.  ``neighbour_ptr`` (n_crack + 1,) /
    ``neighbour_disc`` is a CSR list of the bodies touching each crack's source bodies just
    before the break (needed by the ``contact`` and ``distance``
    rules).  ``step`` and ``duration`` in steps; ``x``, ``y``, radii in m.
    """
    if rule not in RULES:
        raise ValueError(f"unknown clustering rule {rule!r}")
    n = int(np.asarray(step).shape[0])
    use_contacts = rule in ("contact", "distance")
    if use_contacts and (neighbour_ptr is None or neighbour_disc is None):
        raise ValueError(f"rule {rule!r} needs the contact lists of the cracks")
    order = crack_order(step, x, y)
    rmax = np.maximum(np.asarray(radius_i, np.float64), np.asarray(radius_j, np.float64))
    event = np.full(n, -1, dtype=np.int64)
    starts: list[int] = []
    ends: list[int] = []
    discs: list[set[int]] = []
    ring: list[set[int]] = []
    sx: list[float] = []
    sy: list[float] = []
    cnt: list[int] = []
    open_ev: list[int] = []

    def ring_of(c: int) -> set[int]:
        if not use_contacts:
            return set()
        assert neighbour_ptr is not None and neighbour_disc is not None
        return set(neighbour_disc[neighbour_ptr[c] : neighbour_ptr[c + 1]].tolist())

    def related(a: int, b: int) -> bool:
        """Symmetric join relation of two cracks of one step."""
        ba = {int(body_i[a]), int(body_j[a])}
        bb = {int(body_i[b]), int(body_j[b])}
        if not ba.isdisjoint(bb):
            return True
        if use_contacts and (not ring_of(a).isdisjoint(bb) or not ring_of(b).isdisjoint(ba)):
            return True
        if rule == "distance":
            r = cluster_radii * max(float(rmax[a]), float(rmax[b]))
            return (float(x[a]) - float(x[b])) ** 2 + (float(y[a]) - float(y[b])) ** 2 <= r * r
        return False

    def qualifies(c: int, e: int, nb: set[int]) -> bool:
        di, dj = int(body_i[c]), int(body_j[c])
        if di in discs[e] or dj in discs[e]:
            return True
        if use_contacts and (di in ring[e] or dj in ring[e] or not nb.isdisjoint(discs[e])):
            return True
        if rule == "distance":
            cx, cy = sx[e] / cnt[e], sy[e] / cnt[e]
            r = cluster_radii * float(rmax[c])
            return (float(x[c]) - cx) ** 2 + (float(y[c]) - cy) ** 2 <= r * r
        return False

    i = 0
    order_l = order.tolist()
    while i < n:
        s = int(step[order_l[i]])
        j = i
        while j < n and int(step[order_l[j]]) == s:
            j += 1
        block = order_l[i:j]
        open_ev = [e for e in open_ev if ends[e] >= s]
        # cracks of one step: groups of the (symmetric) join relation, so that the result does
        # not depend on the order of the rows within the step
        parent = list(range(len(block)))
        for a in range(len(block)):
            for b in range(a + 1, len(block)):
                if related(block[a], block[b]):
                    parent[_root(parent, b)] = _root(parent, a)
        groups: dict[int, list[int]] = {}
        for k, c in enumerate(block):
            groups.setdefault(_root(parent, k), []).append(c)
        for members in groups.values():  # in order of their first member (x, y order)
            rings = {c: ring_of(c) for c in members}
            joined = -1
            for e in open_ev:
                if any(qualifies(c, e, rings[c]) for c in members):
                    joined = e
                    break
            if joined < 0:
                joined = len(starts)
                starts.append(s)
                ends.append(s)
                discs.append(set())
                ring.append(set())
                sx.append(0.0)
                sy.append(0.0)
                cnt.append(0)
                open_ev.append(joined)
            for c in members:
                ends[joined] = max(ends[joined], s + int(duration[c]))
                discs[joined].update((int(body_i[c]), int(body_j[c])))
                ring[joined].update(rings[c])
                sx[joined] += float(x[c])
                sy[joined] += float(y[c])
                cnt[joined] += 1
                event[c] = joined
        i = j
    return Clustering(
        event=event,
        start=np.asarray(starts, dtype=np.int64),
        end=np.asarray(ends, dtype=np.int64),
    )


def _root(parent: list[int], k: int) -> int:
    """Union-find root with path halving."""
    while parent[k] != k:
        parent[k] = parent[parent[k]]
        k = parent[k]
    return k


def crack_order(step: IntArray, x: FloatArray, y: FloatArray) -> IntArray:
    """Rows in time order; cracks of one step by their crack point (x, then y), not by row.

    The row order within a step follows the bond numbering; the crack points do not.
    """
    n = int(np.asarray(step).shape[0])
    return np.lexsort((np.arange(n), np.asarray(y), np.asarray(x), np.asarray(step)))
