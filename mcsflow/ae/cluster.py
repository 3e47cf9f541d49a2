"""Clustering of cracks into AE events (Hazzard & Young 2002; pfc-lpbm-and-ae.md section 2).

Cracks are visited in time order (step, then row in ``cracks``).  A crack joins a still-open
event, i.e. one whose window end ≥ the crack's step, when the rule says so; otherwise it opens a
new event.  A crack's sources are its two *bodies* (a free disc, or the whole crystal clump a
seed belongs to); rules (``ae.cluster``), each including the previous ones:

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
    order = np.lexsort((np.arange(n), np.asarray(step)))
    event = np.full(n, -1, dtype=np.int64)
    starts: list[int] = []
    ends: list[int] = []
    discs: list[set[int]] = []
    ring: list[set[int]] = []
    sx: list[float] = []
    sy: list[float] = []
    cnt: list[int] = []
    open_ev: list[int] = []
    for c in order.tolist():
        s = int(step[c])
        di, dj = int(body_i[c]), int(body_j[c])
        open_ev = [e for e in open_ev if ends[e] >= s]
        nb: set[int] = set()
        if use_contacts:
            assert neighbour_ptr is not None and neighbour_disc is not None
            nb = set(neighbour_disc[neighbour_ptr[c] : neighbour_ptr[c + 1]].tolist())
        joined = -1
        for e in open_ev:
            shares = di in discs[e] or dj in discs[e]
            touches = use_contacts and (
                di in ring[e] or dj in ring[e] or not nb.isdisjoint(discs[e])
            )
            if shares or touches:
                joined = e
            elif rule == "distance":
                cx, cy = sx[e] / cnt[e], sy[e] / cnt[e]
                r = cluster_radii * max(float(radius_i[c]), float(radius_j[c]))
                if (float(x[c]) - cx) ** 2 + (float(y[c]) - cy) ** 2 <= r * r:
                    joined = e
            if joined >= 0:
                break
        end = s + int(duration[c])
        if joined < 0:
            joined = len(starts)
            starts.append(s)
            ends.append(end)
            discs.append({di, dj})
            ring.append(nb)
            sx.append(float(x[c]))
            sy.append(float(y[c]))
            cnt.append(1)
            open_ev.append(joined)
        else:
            ends[joined] = max(ends[joined], end)
            discs[joined].update((di, dj))
            ring[joined].update(nb)
            sx[joined] += float(x[c])
            sy[joined] += float(y[c])
            cnt[joined] += 1
        event[c] = joined
    return Clustering(
        event=event,
        start=np.asarray(starts, dtype=np.int64),
        end=np.asarray(ends, dtype=np.int64),
    )
