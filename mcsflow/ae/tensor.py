"""Moment tensors of AE events from recorded contact forces (paper eq 17) and their maximum.

For an event with source discs S, centre (x_c, y_c) and window [t0, t1] (steps), at every step t

    M_ij(t) = Σ_contacts ΔF_i(t) R_j(t),   ΔF = F(t) - F(t_join),   R = contact point - centre,

over the contacts of all source discs, each physical contact counted once:

* a contact tracked by several cracks of the event (the same source disc, or both of its ends
  being source discs) is one term; its reference force is the one recorded just before the
  first crack that tracked it (the force before it joined the event) and it contributes from
  that crack's step on;
* sign convention: F is the force the source disc exerts on the other body (minus the stored
  force on ``source``), so an opening crack gives a positive trace (explosive, seismological
  convention).  For a contact between two source discs, F is the force the lower-indexed disc
  exerts on the higher-indexed one;
* if no crack of the event recorded the contact at some step of the window (the window of a
  clustered event can outlast the first crack's taps by more than W_max), its last recorded
  force and contact point are held; the number of held contact-steps is returned as a
  diagnostic.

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


@njit(cache=True)
def accumulate_tensors(
    ev: IntArray,
    ka: IntArray,
    kb: IntArray,
    t: IntArray,
    sigma: FloatArray,
    fx: FloatArray,
    fy: FloatArray,
    cx: FloatArray,
    cy: FloatArray,
    rfx: FloatArray,
    rfy: FloatArray,
    t0: IntArray,
    t1: IntArray,
    xc: FloatArray,
    yc: FloatArray,
    ptr: IntArray,
    m: FloatArray,
    held: IntArray,
    ncontact: IntArray,
) -> None:
    """Eq 17 over rows sorted by (event, contact key, step, crack rank); fills ``m`` in place.

    Rows: shape (n,), step ``t`` absolute, all within [t0[ev], t1[ev]].  ``m`` has shape
    (ptr[-1], 4), row ptr[e] + (t - t0[e]) for event e at step t.
    """
    n = ev.shape[0]
    i = 0
    while i < n:
        e = ev[i]
        a = ka[i]
        b = kb[i]
        j = i + 1
        while j < n and ev[j] == e and ka[j] == a and kb[j] == b:
            j += 1
        refx = sigma[i] * rfx[i]
        refy = sigma[i] * rfy[i]
        ncontact[e] += 1
        tend = t1[e]
        base = ptr[e] - t0[e]
        k = i
        while k < j:
            tk = t[k]
            dfx = sigma[k] * fx[k] - refx
            dfy = sigma[k] * fy[k] - refy
            rx = cx[k] - xc[e]
            ry = cy[k] - yc[e]
            k2 = k + 1
            while k2 < j and t[k2] == tk:
                k2 += 1
            tnext = t[k2] if k2 < j else tend + 1
            if tnext > tend + 1:
                tnext = tend + 1
            mxx = dfx * rx
            mxy = dfx * ry
            myx = dfy * rx
            myy = dfy * ry
            for tt in range(tk, tnext):
                p = base + tt
                m[p, 0] += mxx
                m[p, 1] += mxy
                m[p, 2] += myx
                m[p, 3] += myy
            held[e] += tnext - tk - 1
            k = k2
        i = j


@njit(cache=True)
def peak_moments(
    m: FloatArray,
    ptr: IntArray,
    t0: IntArray,
    peak_step: IntArray,
    peak_m0: FloatArray,
    peak_tensor: FloatArray,
    peak_eig: FloatArray,
    peak_anti: FloatArray,
) -> None:
    """Eqs 18-20 at every step of each event window; keep the step of the largest M0.

    For event e (rows ptr[e]..ptr[e+1]-1 of ``m``): eigenvalues of the symmetric part by the
    closed form, M0(t) by eq 18, the first step of the maximum, the tensor there, its in-plane
    eigenvalues (m1 ≥ m2) and the antisymmetric share |M12 - M21| / 2 / ||M||_F.
    """
    ne = ptr.shape[0] - 1
    for e in range(ne):
        best = -1.0
        bp = ptr[e]
        for p in range(ptr[e], ptr[e + 1]):
            sym = 0.5 * (m[p, 1] + m[p, 2])
            l1, l2 = eig_sym2(m[p, 0], m[p, 3], sym)
            m0 = scalar_moment(l1, l2, 0.0)
            if m0 > best:
                best = m0
                bp = p
                peak_eig[e, 0] = l1
                peak_eig[e, 1] = l2
        peak_m0[e] = best
        peak_step[e] = t0[e] + bp - ptr[e]
        for q in range(4):
            peak_tensor[e, q] = m[bp, q]
        norm = np.sqrt(m[bp, 0] ** 2 + m[bp, 1] ** 2 + m[bp, 2] ** 2 + m[bp, 3] ** 2)
        anti = 0.5 * abs(m[bp, 1] - m[bp, 2])
        peak_anti[e] = anti / norm if norm > 0.0 else 0.0


def orient_and_key(
    ev: IntArray,
    source: IntArray,
    other: IntArray,
    event_disc_codes: IntArray,
    n_disc_code: int,
) -> tuple[IntArray, IntArray, FloatArray]:
    """Contact keys (ka, kb) and orientation signs of tap rows for de-duplication.

    ``event_disc_codes`` is the sorted array of ev * n_disc_code + disc for every source disc
    of every event.  Disc–disc contacts whose both ends are source discs of the row's event get
    the unordered key (min, max) and sign -1 if ``source`` is the lower index else +1; all
    others the key (source, other) and sign -1 (force exerted by the source disc).
    """
    code = ev * n_disc_code + np.maximum(other, 0)
    pos = np.searchsorted(event_disc_codes, code)
    pos = np.minimum(pos, max(event_disc_codes.shape[0] - 1, 0))
    if event_disc_codes.size:
        both = (other >= 0) & (event_disc_codes[pos] == code)
    else:
        both = np.zeros(other.shape, dtype=bool)
    lo = np.minimum(source, other)
    hi = np.maximum(source, other)
    ka = np.where(both, lo, source)
    kb = np.where(both, hi, other)
    sigma = np.where(both & (source == hi), 1.0, -1.0)
    return ka, kb, sigma
