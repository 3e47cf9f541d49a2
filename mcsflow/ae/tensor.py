"""Moment tensors of AE events from recorded contact forces (paper eq 17) and their maximum.

An event's source is a set of *bodies* (a free disc, or a whole crystal clump): the two bodies
of every crack of the event.  At every step t of the event window [t0, t_end]

    M_ij(t) = Σ_rows ΔF_i(t) R_j(t),   ΔF = F(t) - F_ref,   R = contact point - event centre,

where each row is one contact of a member disc of a source body (``source``) with another body
(``other``), and F is the force the source disc *exerts* on the other body (minus the stored
force on ``source``).  Every contact of a source body is taken from its own side, so a contact
between two source bodies enters twice with opposite forces at the same point and cancels, as
internal forces do; nothing depends on how the discs are numbered.  Per key (source, other):

* rows recorded by several cracks of the event are one term; its reference is the one of the
  first crack that recorded it (the force just before its body joined the event, 0 for a contact
  that formed later) and it contributes from that row's step on; at a step recorded by several
  cracks the earliest crack's row is used (all records of one physical contact agree);
* between two recorded steps the last recorded force and point are held (a store written by
  this engine has no such gap; the count is returned as a diagnostic).

The sums use Neumaier's compensated summation, so the catalog does not depend on the order of
the terms (a renumbering of the discs reorders them) beyond a few ulps of the result.

Tensors are stored as (Mxx, Mxy, Myx, Myy) with Mxy = Σ ΔF_x R_y [N·m per m thickness].
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

from mcsflow.ae.eigen import eig_sym2
from mcsflow.ae.magnitude import scalar_moment

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

#: a body-tap tensor with M0 at or below this share of the magnitude of its terms is 0
RESOLUTION = 1e-12

#: values of the catalog's ``truncated`` flag
COMPLETE = 0
CUT_BY_WINDOW_MAX = 1
CUT_BY_RUN_END = 2


@njit(cache=True, inline="always")
def _add(m: FloatArray, c: FloatArray, p: int, q: int, x: float) -> None:
    """Neumaier step: m[p, q] += x with the lost low part kept in c[p, q]."""
    s = m[p, q]
    t = s + x
    if abs(s) >= abs(x):
        c[p, q] += (s - t) + x
    else:
        c[p, q] += (x - t) + s
    m[p, q] = t


@njit(cache=True, inline="always")
def _hold(
    m: FloatArray,
    c: FloatArray,
    base: int,
    t0: int,
    t1: int,
    vxx: float,
    vxy: float,
    vyx: float,
    vyy: float,
) -> None:
    """Add the tensor (vxx, vxy, vyx, vyy) to rows base + t of ``m`` for the steps t0 <= t < t1
    (a row's value holds until the next row), compensated in ``c`` (:func:`_add`)."""
    for tt in range(t0, t1):
        p = base + tt
        _add(m, c, p, 0, vxx)
        _add(m, c, p, 1, vxy)
        _add(m, c, p, 2, vyx)
        _add(m, c, p, 3, vyy)


@njit(cache=True)
def accumulate_tensors(
    ev: IntArray,
    ka: IntArray,
    kb: IntArray,
    t: IntArray,
    fx: FloatArray,
    fy: FloatArray,
    cx: FloatArray,
    cy: FloatArray,
    rfx: FloatArray,
    rfy: FloatArray,
    t0: IntArray,
    tlim: IntArray,
    xc: FloatArray,
    yc: FloatArray,
    ptr: IntArray,
    m: FloatArray,
    held: IntArray,
    ncontact: IntArray,
) -> None:
    """Eq 17 over rows sorted by (event, source, other, step, crack rank); fills ``m``.

    Rows: shape (n,), ``fx, fy`` the stored force on the source disc, step ``t`` absolute, all
    within [t0[ev], tlim[ev]].  ``m`` has shape (ptr[-1], 4), row ptr[e] + (t - t0[e]) for event
    e at step t; it holds the compensated sums on return.
    """
    n = ev.shape[0]
    comp = np.zeros_like(m)
    i = 0
    while i < n:
        e = ev[i]
        a = ka[i]
        b = kb[i]
        j = i + 1
        while j < n and ev[j] == e and ka[j] == a and kb[j] == b:
            j += 1
        refx = rfx[i]
        refy = rfy[i]
        ncontact[e] += 1
        tend = tlim[e]
        base = ptr[e] - t0[e]
        k = i
        while k < j:
            tk = t[k]
            # exerted force change: -(F_on_source - F_ref)
            dfx = refx - fx[k]
            dfy = refy - fy[k]
            rx = cx[k] - xc[e]
            ry = cy[k] - yc[e]
            k2 = k + 1
            while k2 < j and t[k2] == tk:
                k2 += 1
            tnext = t[k2] if k2 < j else tend + 1
            if tnext > tend + 1:
                tnext = tend + 1
            _hold(m, comp, base, tk, tnext, dfx * rx, dfx * ry, dfy * rx, dfy * ry)
            held[e] += tnext - tk - 1
            k = k2
        i = j
    for p in range(m.shape[0]):
        for q in range(4):
            m[p, q] += comp[p, q]


@njit(cache=True)
def accumulate_body_tensors(
    eb_ev: IntArray,
    eb_join: IntArray,
    eb_lo: IntArray,
    eb_hi: IntArray,
    ref_eb: IntArray,
    ref_cx: FloatArray,
    ref_cy: FloatArray,
    ref_fx: FloatArray,
    ref_fy: FloatArray,
    step: IntArray,
    fx: FloatArray,
    fy: FloatArray,
    mxx: FloatArray,
    mxy: FloatArray,
    myx: FloatArray,
    myy: FloatArray,
    ox: FloatArray,
    oy: FloatArray,
    ncontacts: IntArray,
    # the event frame, in the order accumulate_tensors takes it (kernels take flat arrays)
    t0: IntArray,
    tlim: IntArray,
    xc: FloatArray,
    yc: FloatArray,
    ptr: IntArray,
    m: FloatArray,
    ncon: IntArray,
    held: IntArray,
    steps_in: IntArray,
) -> None:
    """Eq 17 from body taps (layout 3); fills ``m`` (compensated sums) and ``ncon``.

    Event body k (event ``eb_ev[k]``, joined at step ``eb_join[k]``) owns the body rows
    ``eb_lo[k]:eb_hi[k]`` (its rows at steps join..tlim, step order) and the break-step
    contact rows r with ``ref_eb[r] == k`` (point ``ref_c``, reference force on the source
    ``ref_f``).  At every step t >= join up to tlim it adds

        (T_ij + S_i (o_j - x0_j))(t) - Σ_r (-ref_f_i) (ref_c_j - x0_j)

    with S = (fx, fy) the force the body exerts and T = (mxx, mxy, myx, myy) its first moment
    about the body centre o.  A step without a row holds the last one (counted in ``held``;
    ``steps_in`` counts the body-steps).  ``m`` has shape (ptr[-1], 4), row ptr[e] + t - t0[e].

    Resolution: the body sums and the reference are sums of many terms, so a tensor whose
    contacts did not change comes out as rounding noise, not 0.  At each step the magnitude
    of what was summed is estimated from the references, Σ |F_ref| (|c - o| + |o - x0|) over
    the joined bodies (o the body centre at its join), and a tensor with M0 at or below
    :data:`RESOLUTION` times it is set to 0 (an event with only internal changes, such as a
    pair whose one bond was its only contact, has M0 = 0 as with per-contact taps).
    """
    nk = eb_ev.shape[0]
    comp = np.zeros_like(m)
    ref = np.zeros((nk, 4))
    rcomp = np.zeros((nk, 4))
    magk = np.zeros(nk)
    mag = np.zeros(m.shape[0])
    for r in range(ref_eb.shape[0]):
        k = ref_eb[r]
        e = eb_ev[k]
        rx = ref_cx[r] - xc[e]
        ry = ref_cy[r] - yc[e]
        lo = eb_lo[k]
        bx = ox[lo] if lo < eb_hi[k] else xc[e]
        by = oy[lo] if lo < eb_hi[k] else yc[e]
        arm = np.hypot(ref_cx[r] - bx, ref_cy[r] - by) + np.hypot(bx - xc[e], by - yc[e])
        magk[k] += np.hypot(ref_fx[r], ref_fy[r]) * arm
        # exerted reference force: minus the stored force on the source disc
        _add(ref, rcomp, k, 0, -ref_fx[r] * rx)
        _add(ref, rcomp, k, 1, -ref_fx[r] * ry)
        _add(ref, rcomp, k, 2, -ref_fy[r] * rx)
        _add(ref, rcomp, k, 3, -ref_fy[r] * ry)
    for k in range(nk):
        for q in range(4):
            ref[k, q] += rcomp[k, q]
    for k in range(nk):
        e = eb_ev[k]
        tend = tlim[e]
        base = ptr[e] - t0[e]
        lo = eb_lo[k]
        hi = eb_hi[k]
        if lo >= hi:
            continue
        steps_in[e] += tend - eb_join[k] + 1
        for i in range(lo, hi):
            tk = step[i]
            tnext = step[i + 1] if i + 1 < hi else tend + 1
            if tnext > tend + 1:
                tnext = tend + 1
            ax = ox[i] - xc[e]
            ay = oy[i] - yc[e]
            vxx = mxx[i] + fx[i] * ax - ref[k, 0]
            vxy = mxy[i] + fx[i] * ay - ref[k, 1]
            vyx = myx[i] + fy[i] * ax - ref[k, 2]
            vyy = myy[i] + fy[i] * ay - ref[k, 3]
            _hold(m, comp, base, tk, tnext, vxx, vxy, vyx, vyy)
            for p in range(base + tk, base + tnext):
                ncon[p] += ncontacts[i]
                mag[p] += magk[k]
            held[e] += tnext - tk - 1
    for p in range(m.shape[0]):
        for q in range(4):
            m[p, q] += comp[p, q]
        if _m0_at(m, p) <= RESOLUTION * mag[p]:
            for q in range(4):
                m[p, q] = 0.0


@njit(cache=True, inline="always")
def _m0_at(m: FloatArray, p: int) -> float:
    sym = 0.5 * (m[p, 1] + m[p, 2])
    l1, l2 = eig_sym2(m[p, 0], m[p, 3], sym)
    return scalar_moment(l1, l2, 0.0)


@njit(cache=True)
def close_windows(
    m: FloatArray,
    ptr: IntArray,
    t0: IntArray,
    t1: IntArray,
    tlim: IntArray,
    window_max: int,
    end_step: IntArray,
    truncated: IntArray,
    peak_step: IntArray,
    peak_m0: FloatArray,
    peak_tensor: FloatArray,
    peak_eig: FloatArray,
    peak_anti: FloatArray,
) -> None:
    """Close each event window so that it holds the peak; eqs 18-20 at the peak.

    Event e has M(t) for t in [t0[e], tlim[e]] (rows ptr[e]..ptr[e+1]-1 of ``m``; tlim is the
    last step every crack of the event has taps for) and the nominal window end t1[e] from
    clustering.  Rule: the window ends at t1; if the scalar moment M0 reaches its maximum over
    [t0, t1] only at t1 (still rising), the window is extended step by step to the first step
    at which M0 is below the maximum so far, so the peak is inside the window and followed by a
    lower value.  A window that needs steps beyond tlim ends at tlim and is flagged
    ``truncated``: :data:`CUT_BY_WINDOW_MAX` when tlim = t0 + W_max, else
    :data:`CUT_BY_RUN_END` (the taps of a crack stopped at the end of the run).

    The peak is the first step of the maximum M0 inside the closed window; the tensor there,
    its in-plane eigenvalues (m1 ≥ m2) and the antisymmetric share |M12 - M21| / 2 / ||M||_F.
    """
    ne = ptr.shape[0] - 1
    for e in range(ne):
        lim = tlim[e]
        reason = CUT_BY_WINDOW_MAX if lim >= t0[e] + window_max else CUT_BY_RUN_END
        nominal = t1[e]
        cut = nominal > lim
        stop = lim if cut else nominal
        best = -1.0
        bp = ptr[e]
        for p in range(ptr[e], ptr[e] + stop - t0[e] + 1):
            v = _m0_at(m, p)
            if v > best:
                best = v
                bp = p
        end = stop
        flag = reason if cut else COMPLETE
        if not cut and bp == ptr[e] + stop - t0[e]:
            # still rising at the nominal end: extend to the first lower value
            flag = reason
            end = lim
            for t in range(stop + 1, lim + 1):
                p = ptr[e] + t - t0[e]
                v = _m0_at(m, p)
                if v < best:
                    end = t
                    flag = COMPLETE
                    break
                if v > best:
                    best = v
                    bp = p
        end_step[e] = end
        truncated[e] = flag
        peak_m0[e] = best
        peak_step[e] = t0[e] + bp - ptr[e]
        sym = 0.5 * (m[bp, 1] + m[bp, 2])
        l1, l2 = eig_sym2(m[bp, 0], m[bp, 3], sym)
        peak_eig[e, 0] = l1
        peak_eig[e, 1] = l2
        for q in range(4):
            peak_tensor[e, q] = m[bp, q]
        norm = np.sqrt(m[bp, 0] ** 2 + m[bp, 1] ** 2 + m[bp, 2] ** 2 + m[bp, 3] ** 2)
        anti = 0.5 * abs(m[bp, 1] - m[bp, 2])
        peak_anti[e] = anti / norm if norm > 0.0 else 0.0
