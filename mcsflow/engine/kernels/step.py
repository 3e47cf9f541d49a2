"""The fused step loop: one compiled call advances a block of steps.

Order of work inside step s (PFC cycle: law of motion, then force-displacement):
1. buffer high-water check (returns before any change), 2. per chunk of discs, the gather of
the forces of step s − 1 and the motion of those discs, then clumps (local damping), walls
translate, radii grow (genesis only), NaN/runaway check, 3. neighbour rebuild when a disc or
wall moved more than half the skin (disc displacement + radius growth), 4. linear contacts,
wall contacts and parallel bonds in one parallel pass (history double-buffered), 5. cracks,
AE break entries and body taps (serial, rare), 6. AE tap rows (break step) and body-tap rows,
wall servo (genesis only), 7. commit (flip the history row, step += 1).
A block can stop early with a status (see ``layout``); the Python layer answers and calls again,
and the result is identical to an uninterrupted run (every piece of state lives in the arrays).
``iv[IV_PHASE]`` says where a stopped step resumes: 0 at its start, 1 after the motion (before
any rebuild and the force pass), 2 after the force pass (a NEED_TAPS stop of the crack pass).
"""

import math

import numpy as np
from numba import njit

from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.body_taps import write_body_taps
from mcsflow.engine.kernels.forces import force_pass, gather
from mcsflow.engine.kernels.motion import first_bad, move_clumps, move_discs, move_walls
from mcsflow.engine.kernels.neighbours import needs_rebuild, rebuild, walls_moved
from mcsflow.engine.kernels.quasistatic import grow_radii, servo_walls
from mcsflow.engine.kernels.tap_geometry import relink_taps
from mcsflow.engine.kernels.taps import process_cracks, write_taps


@njit(cache=True)
def compute_forces(D, W, P, WC, B, K, iv, fp, dt_incr):
    """Forces at the current positions with displacement increments over ``dt_incr`` (0: none).

    Used once when a simulation starts; results of the history rows are not committed.
    """
    n = D.x.shape[0]
    nb = B.i.shape[0]
    p = iv[L.IV_PARITY]
    chunk_breaks = np.zeros(L.NCHUNK, dtype=np.int64)
    force_pass(
        D, W, P, WC, B, K, iv[L.IV_NPAIRS], iv[L.IV_NWC], nb, dt_incr, p, L.NCHUNK, chunk_breaks
    )
    for b in range(nb):
        B.brk[b] = 0
    gather(D, P, WC, B, n, L.NCHUNK)


@njit(cache=True)
def break_counts(B, nb, nchunk, chunk_breaks):
    """``chunk_breaks[c]``: bonds of chunk c flagged in ``B.brk`` (as the force pass counts)."""
    for c in range(nchunk):
        k = 0
        for b in range(c * nb // nchunk, (c + 1) * nb // nchunk):
            if B.brk[b] != 0:
                k += 1
        chunk_breaks[c] = k


@njit(cache=True)
def do_rebuild(D, W, P, WC, iv, fp):
    """Rebuild the neighbour lists now; returns a status (OK or NEED_*)."""
    n = D.x.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, D.r[i])
    need, which = rebuild(
        D, W, P, WC, iv, n, fp[L.FP_SKIN], rmax, iv[L.IV_PARITY], iv[L.IV_NPAIRS], iv[L.IV_NWC]
    )
    if need > 0:
        iv[L.IV_NEED] = need
        return L.ST_NEED_PAIRS if which == 1 else L.ST_NEED_WALLC
    fp[L.FP_GROWN] = 0.0
    return L.ST_OK


@njit(cache=True)
def run_block(D, C, W, P, WC, B, T, K, iv, fp, nsteps):
    """Advance up to ``nsteps`` steps; returns the status and sets ``iv[IV_STATUS]``."""
    n = D.x.shape[0]
    nb = B.i.shape[0]
    dt = fp[L.FP_DT]
    alpha = fp[L.FP_ALPHA]
    half_skin = 0.5 * fp[L.FP_SKIN]
    bad = np.empty(L.NCHUNK, dtype=np.int64)
    disp = np.zeros(L.NCHUNK, dtype=np.float64)
    cbad = np.empty(C.x.shape[0], dtype=np.int64)
    cdisp = np.zeros(C.x.shape[0], dtype=np.float64)
    h2 = half_skin * half_skin
    rebuild_due = False
    chunk_breaks = np.zeros(L.NCHUNK, dtype=np.int64)
    cap_c = T.c_step.shape[0]
    cap_a = T.a_crack.shape[0]
    cap_t = T.t_crack.shape[0]
    taps_on = iv[L.IV_TAPS_ON] == 1
    sv_load = np.zeros(W.x0.shape[0], dtype=np.float64)
    sv_count = np.zeros(W.x0.shape[0], dtype=np.float64)
    done = 0
    status = L.ST_OK
    while done < nsteps:
        step = iv[L.IV_STEP] + 1
        if iv[L.IV_PHASE] == 0:
            if nb > 0:
                if cap_c - iv[L.IV_NCRACK] < cap_c // 2:
                    status = L.ST_BUFFERS_FULL
                    break
                if taps_on and (
                    cap_a - iv[L.IV_NACT] < cap_a // 2
                    or cap_t - iv[L.IV_NTAP] < cap_a
                    or T.u_step.shape[0] - iv[L.IV_NBTAP] < iv[L.IV_NSLOT]
                ):
                    status = L.ST_BUFFERS_FULL
                    break
            move_discs(
                D,
                P,
                WC,
                B,
                n,
                dt,
                alpha,
                fp[L.FP_GX],
                fp[L.FP_GY],
                fp[L.FP_VMAX],
                L.NCHUNK,
                bad,
                disp,
            )
            b1 = first_bad(bad)
            dmax = 0.0
            for c in range(L.NCHUNK):
                dmax = max(dmax, disp[c])
            if C.x.shape[0] > 0:
                move_clumps(D, C, dt, alpha, fp[L.FP_GX], fp[L.FP_GY], fp[L.FP_VMAX], cbad, cdisp)
                for c in range(C.x.shape[0]):
                    dmax = max(dmax, cdisp[c])
                b2 = first_bad(cbad)
                if b2 >= 0 and (b1 < 0 or b2 < b1):
                    b1 = b2
            if b1 >= 0:
                iv[L.IV_BAD_DISC] = b1
                iv[L.IV_BAD_STEP] = step
                status = L.ST_RUNAWAY
                break
            move_walls(W, dt)
            if iv[L.IV_GROW_LEFT] > 0:
                grow_radii(D, n)
                iv[L.IV_GROW_LEFT] -= 1
                fp[L.FP_GROWN] += fp[L.FP_DRMAX]
            iv[L.IV_PHASE] = 1
            grown = fp[L.FP_GROWN]
            if grown > 0.0:
                rebuild_due = math.sqrt(dmax) + grown > half_skin or walls_moved(W, h2)
            else:
                rebuild_due = dmax > h2 or walls_moved(W, h2)
        elif iv[L.IV_PHASE] == 1 and not rebuild_due:
            # resumed mid-step (phase 1): check the displacements again
            rebuild_due = needs_rebuild(D, W, n, half_skin, fp[L.FP_GROWN])
        p = iv[L.IV_PARITY]
        if iv[L.IV_PHASE] == 1:
            if rebuild_due:
                status = do_rebuild(D, W, P, WC, iv, fp)
                if status != L.ST_OK:
                    break
                relink_taps(P, WC, B, T, iv)
                rebuild_due = False
            npairs, nwc = iv[L.IV_NPAIRS], iv[L.IV_NWC]
            force_pass(D, W, P, WC, B, K, npairs, nwc, nb, dt, p, L.NCHUNK, chunk_breaks)
            iv[L.IV_PHASE] = 2
        else:
            # resumed after a NEED_TAPS stop (phase 2): this step's force pass is done (the
            # bond history is updated in place, so it is not redone); its breaks are in B.brk
            break_counts(B, nb, L.NCHUNK, chunk_breaks)
        nbrk = 0
        for c in range(L.NCHUNK):
            nbrk += chunk_breaks[c]
        if nbrk > 0:
            need = process_cracks(D, C, W, P, WC, B, T, iv, fp, nb, L.NCHUNK, chunk_breaks, step, p)
            if need > 0:
                status = L.ST_NEED_TAPS
                break
        if taps_on:
            write_taps(D, W, P, WC, B, T, iv, step)
            write_body_taps(D, C, W, P, WC, B, T, iv, step)
        if iv[L.IV_SERVO] == 1:
            servo_walls(W, WC, K, iv[L.IV_NWC], dt, sv_load, sv_count)
        iv[L.IV_PARITY] = 1 - p
        iv[L.IV_STEP] = step
        iv[L.IV_PHASE] = 0
        done += 1
    # forces of the last completed step on every disc (for diagnostics; the next step's
    # motion pass gathers them again, identically)
    gather(D, P, WC, B, n, L.NCHUNK)
    iv[L.IV_STATUS] = status
    return status
