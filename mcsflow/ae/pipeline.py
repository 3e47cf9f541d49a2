"""The AE analysis stage: run store (``cracks``, ``ae_taps``) -> ``events`` catalog.

Two parallel phases over independent pieces, each a module-level task that opens the store
itself and returns small numpy arrays (so it runs the same in-process or on Dask workers):

1. contact rings of the cracks (bodies touching the source bodies just before each break),
   needed by the ``contact`` and ``distance`` clustering rules;
2. moment tensors (eq 17) at every step of every event window, eigenvalues (eqs 19-20), M0
   (eq 18), the window close (:func:`mcsflow.ae.tensor.close_windows`) and the peak, for
   batches of whole events.

Clustering itself (:mod:`mcsflow.ae.cluster`) is sequential in time and cheap.  Every event is
computed from its own rows in a fixed order, so the catalog does not depend on how events are
batched or how many workers run the batches.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from mcsflow.ae.cluster import Clustering, cluster_cracks, crack_order
from mcsflow.ae.store import open_group, read_rows
from mcsflow.ae.tensor import accumulate_body_tensors, accumulate_tensors, close_windows
from mcsflow.ae.windows import check_window_max, crack_durations
from mcsflow.config.ae import AEConfig
from mcsflow.errors import InputFileError

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

CRACK_VARS = (
    "step",
    "time",
    "x",
    "y",
    "disc_i",
    "disc_j",
    "mode",
    "radius_i",
    "radius_j",
    "shear_wave_speed",
    "tap_start",
    "tap_count",
)
OPTIONAL_CRACK_VARS = ("bond_energy", "body_i", "body_j")
TAP_VARS = ("crack", "source", "other", "offset", "fx", "fy", "cx", "cy", "ref_fx", "ref_fy")
BODY_TAP_VARS = ("body", "other_body")
RING_VARS = ("crack", "offset")
#: columns of ``ae_body_taps`` (layout 3) the tensors need
BODY_ROW_VARS = ("step", "body", "fx", "fy", "mxx", "mxy", "myx", "myy", "x", "y", "n_contacts")

#: note stored in the catalog attrs for a store written before body-wide taps (layout 1)
LAYOUT1_NOTE = (
    "store layout 1: no body ids (each disc taken as its own body; a crystal's other seeds are "
    "not sources) and the taps hold only the contacts present at each break (contacts formed "
    "during a window are missing); re-run the study for body-wide taps"
)

#: the ``[ae]`` keys the engine's event taps are grouped by (``ae_taps`` attr ``tap_ae``)
TAP_RULE_KEYS = ("window", "window_steps", "window_time", "cluster", "cluster_radii")

#: ``mapper(fn, items)`` runs ``fn(*item)`` for every item and returns the results in order
Mapper = Callable[[Callable[..., Any], Sequence[tuple[Any, ...]]], list[Any]]


def serial_map(fn: Callable[..., Any], items: Sequence[tuple[Any, ...]]) -> list[Any]:
    """In-process :data:`Mapper`."""
    return [fn(*it) for it in items]


@dataclass(frozen=True, slots=True)
class RunInputs:
    """What the analysis needs from a store besides the taps themselves."""

    path: str
    cracks: dict[str, np.ndarray]
    window_max: int
    timestep: float
    n_taps: int
    bodies: bool  # the store carries body ids (layout 2); else discs stand for bodies
    body_steps: IntArray | None = None  # ae_body_taps.step (layout 3); None: per-contact taps
    tap_rule: str = "window_max"  # ae_taps attr tap_rule (absent: window_max)
    tap_ae: str = ""  # ae_taps attr tap_ae: the [ae] rules the event taps were grouped by

    @property
    def body_taps(self) -> bool:
        """The store has body taps (layout 3): eq 17 from the per-body sums."""
        return self.body_steps is not None


def load_inputs(path: str | os.PathLike[str]) -> RunInputs:
    """Read the ``cracks`` table and the ``ae_taps`` attrs; one-line errors on a bad layout."""
    cr = open_group(path, "cracks")
    taps = open_group(path, "ae_taps")
    for group, ds, names in (("cracks", cr, CRACK_VARS), ("ae_taps", taps, TAP_VARS)):
        missing = [v for v in names if v not in ds.variables]
        if missing:
            raise InputFileError(f"{path}: group {group!r} lacks variable(s) {', '.join(missing)}")
    for key in ("window_max", "timestep"):
        if key not in taps.attrs:
            raise InputFileError(f"{path}: ae_taps attrs lack {key!r}")
    names = list(CRACK_VARS) + [v for v in OPTIONAL_CRACK_VARS if v in cr.variables]
    # read the (committed) rows straight from zarr: no dask graph, no trip through a cluster
    cracks = read_rows(path, "cracks", names, [(0, int(cr.sizes.get("crack", 0)))])
    bodies = "body_i" in cracks and all(v in taps.variables for v in BODY_TAP_VARS)
    if not bodies:
        cracks["body_i"] = cracks["disc_i"].astype(np.int64)
        cracks["body_j"] = cracks["disc_j"].astype(np.int64)
    n_taps = int(taps.sizes.get("tap", 0))
    end = cracks["tap_start"] + cracks["tap_count"]
    if end.size and (int(cracks["tap_start"].min()) < 0 or int(end.max()) > n_taps):
        raise InputFileError(f"{path}: cracks.tap_start/tap_count point outside ae_taps")
    body_steps = None
    if (Path(path) / "ae_body_taps" / "zarr.json").is_file():
        bt = open_group(path, "ae_body_taps")
        missing = [v for v in BODY_ROW_VARS if v not in bt.variables]
        if missing:
            raise InputFileError(
                f"{path}: group 'ae_body_taps' lacks variable(s) {', '.join(missing)}"
            )
        nb = int(bt.sizes.get("body_tap", 0))
        body_steps = read_rows(path, "ae_body_taps", ["step"], [(0, nb)])["step"].astype(np.int64)
        if body_steps.size and np.any(np.diff(body_steps) < 0):
            raise InputFileError(f"{path}: ae_body_taps rows are not in step order")
    return RunInputs(
        path=str(path),
        cracks=cracks,
        window_max=int(taps.attrs["window_max"]),
        timestep=float(taps.attrs["timestep"]),
        n_taps=n_taps,
        bodies=bodies,
        body_steps=body_steps,
        tap_rule=str(taps.attrs.get("tap_rule", "window_max")),
        tap_ae=str(taps.attrs.get("tap_ae", "")),
    )


def tap_ranges(tap_start: IntArray, tap_count: IntArray) -> list[tuple[int, int]]:
    """Merged half-open row ranges of ``ae_taps`` covering the given cracks."""
    a = np.asarray(tap_start, np.int64)
    b = a + np.asarray(tap_count, np.int64)
    order = np.argsort(a, kind="stable")
    out: list[tuple[int, int]] = []
    for lo, hi in zip(a[order].tolist(), b[order].tolist(), strict=True):
        if hi <= lo:
            continue
        if out and lo <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


# ----------------------------------------------------------------------------- phase 1: rings
def task_rings(
    path: str, ranges: list[tuple[int, int]], crack_rows: IntArray, bodies: bool = True
) -> IntArray:
    """(k, 2) array of (crack, other body) at offset 0 for the given (sorted) crack rows.

    ``bodies=False`` (layout 1): the ``other`` disc stands for its body.
    """
    col = "other_body" if bodies else "other"
    cols = read_rows(path, "ae_taps", [*RING_VARS, col], ranges)
    crack = cols["crack"].astype(np.int64)
    keep = (cols["offset"] == 0) & (cols[col] >= 0) & _member(crack, crack_rows)
    pairs = np.stack([crack[keep], cols[col][keep].astype(np.int64)], axis=1)
    return np.unique(pairs, axis=0) if pairs.size else pairs.reshape(0, 2)


def _member(values: IntArray, sorted_set: IntArray) -> npt.NDArray[np.bool_]:
    if sorted_set.size == 0:
        return np.zeros(values.shape, dtype=bool)
    pos = np.minimum(np.searchsorted(sorted_set, values), sorted_set.size - 1)
    return sorted_set[pos] == values


def contact_rings(inp: RunInputs, cfg: AEConfig, mapper: Mapper) -> tuple[IntArray, IntArray]:
    """CSR (ptr (n_crack + 1,), body) of the bodies touching each crack's source bodies."""
    n = inp.cracks["step"].shape[0]
    items = []
    for lo in range(0, n, cfg.cracks_per_task):
        rows = np.arange(lo, min(n, lo + cfg.cracks_per_task), dtype=np.int64)
        ranges = tap_ranges(inp.cracks["tap_start"][rows], inp.cracks["tap_count"][rows])
        items.append((inp.path, ranges, rows, inp.bodies))
    parts = mapper(task_rings, items)
    pairs = np.concatenate(parts) if parts else np.zeros((0, 2), np.int64)
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(ptr, pairs[:, 0] + 1, 1)
    return np.cumsum(ptr), pairs[:, 1].copy()


# --------------------------------------------------------------------------- phase 2: tensors
def task_events(path: str, spec: dict[str, Any]) -> dict[str, np.ndarray]:
    """Peak moment tensor of each event of one batch (eqs 17-20); see :mod:`mcsflow.ae.tensor`.

    ``spec``: ``ranges`` (tap rows), ``crack_rows`` (sorted), per crack ``crack_event`` (local
    event), ``crack_step``, ``crack_rank`` (time order); per event ``t0``, ``t1`` (nominal
    window end), ``xc``, ``yc``; ``window_max``.  The tensor is built over [t0, tlim] with tlim
    the last step that every crack of the event has taps for (its step plus its largest
    recorded offset), then each window is closed by :func:`close_windows`.
    """
    if spec.get("body_ranges") is not None:
        return task_events_bodies(path, spec)
    cols = read_rows(path, "ae_taps", list(TAP_VARS), spec["ranges"])
    crack_rows: IntArray = spec["crack_rows"]
    wmax = int(spec["window_max"])
    crack = cols["crack"].astype(np.int64)
    keep = _member(crack, crack_rows)
    local = np.searchsorted(crack_rows, crack[keep])
    offset = cols["offset"][keep].astype(np.int64)
    crack_ev: IntArray = spec["crack_event"]
    crack_step: IntArray = spec["crack_step"]
    t0: IntArray = spec["t0"]
    t1: IntArray = spec["t1"]
    ne = t0.shape[0]
    # tap coverage: a crack without rows (taps off) counts as covered for W_max steps
    maxoff = np.full(crack_rows.shape[0], -1, dtype=np.int64)
    np.maximum.at(maxoff, local, offset)
    cover = crack_step + np.where(maxoff >= 0, maxoff, wmax)
    tlim = np.full(ne, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(tlim, crack_ev, cover)
    tlim = np.maximum(tlim, t0)
    ev = crack_ev[local]
    t = crack_step[local] + offset
    inwin = t <= tlim[ev]
    ev, t, local = ev[inwin], t[inwin], local[inwin]
    sel = {k: cols[k][keep][inwin] for k in TAP_VARS if k not in ("crack", "offset")}
    source = sel["source"].astype(np.int64)
    other = sel["other"].astype(np.int64)
    rank = spec["crack_rank"][local]
    order = np.lexsort((rank, t, other, source, ev))
    lengths = tlim - t0 + 1
    ptr = np.zeros(ne + 1, dtype=np.int64)
    np.cumsum(lengths, out=ptr[1:])
    m = np.zeros((int(ptr[-1]), 4))
    held = np.zeros(ne, dtype=np.int64)
    ncontact = np.zeros(ne, dtype=np.int64)
    f64 = {k: np.ascontiguousarray(sel[k][order], dtype=np.float64) for k in TAP_VARS[4:]}
    accumulate_tensors(
        np.ascontiguousarray(ev[order]),
        np.ascontiguousarray(source[order]),
        np.ascontiguousarray(other[order]),
        np.ascontiguousarray(t[order]),
        f64["fx"],
        f64["fy"],
        f64["cx"],
        f64["cy"],
        f64["ref_fx"],
        f64["ref_fy"],
        t0,
        tlim,
        spec["xc"],
        spec["yc"],
        ptr,
        m,
        held,
        ncontact,
    )
    out = _close(m, ptr, t0, t1, tlim, wmax)
    out["held"] = held
    out["n_contacts"] = ncontact
    return out


def _close(
    m: FloatArray, ptr: IntArray, t0: IntArray, t1: IntArray, tlim: IntArray, wmax: int
) -> dict[str, np.ndarray]:
    """Window close and peak of every event (:func:`close_windows`)."""
    ne = t0.shape[0]
    out = {
        "end_step": np.zeros(ne, dtype=np.int64),
        "truncated": np.zeros(ne, dtype=np.int64),
        "peak_step": np.zeros(ne, dtype=np.int64),
        "m0": np.zeros(ne),
        "tensor": np.zeros((ne, 4)),
        "eig": np.zeros((ne, 2)),
        "antisym": np.zeros(ne),
    }
    close_windows(
        m,
        ptr,
        t0,
        t1,
        tlim,
        wmax,
        out["end_step"],
        out["truncated"],
        out["peak_step"],
        out["m0"],
        out["tensor"],
        out["eig"],
        out["antisym"],
    )
    return out


def task_events_bodies(path: str, spec: dict[str, Any]) -> dict[str, np.ndarray]:
    """Peak moment tensor of each event of one batch from the body taps (layout 3).

    Each event's source bodies join it with their first crack of the event (in time order) at
    that crack's step s_b; from then on a body contributes, at every step t,

        A_ij(t) - A_ij^ref,   A_ij = Σ F_i (c_j - x0_j) = T_ij + S_i (o_j - x0_j),

    F the force the body exerts on each of its contacts, c the contact point, x0 the event
    centre; S, T, o from its ``ae_body_taps`` row at t; A^ref the same sum over the break-step
    rows of the joining crack (``ae_taps``, offset 0) with the reference forces (just before
    the break).  Contacts between two source bodies enter from both sides and cancel.  The
    tensor is built over [t0, tlim] (tlim: the last step every crack of the event has body
    taps for, at most t0 + W_max), then each window is closed by :func:`close_windows`.
    """
    crack_rows: IntArray = spec["crack_rows"]
    wmax = int(spec["window_max"])
    crack_ev: IntArray = spec["crack_event"]
    crack_step: IntArray = spec["crack_step"]
    rank: IntArray = spec["crack_rank"]
    bi: IntArray = spec["crack_body_i"]
    bj: IntArray = spec["crack_body_j"]
    t0: IntArray = spec["t0"]
    t1: IntArray = spec["t1"]
    xc: FloatArray = spec["xc"]
    yc: FloatArray = spec["yc"]
    ne = t0.shape[0]
    nc = crack_rows.shape[0]
    # body rows, sorted by (body, step)
    bt = read_rows(path, "ae_body_taps", list(BODY_ROW_VARS), spec["body_ranges"])
    b_body = bt["body"].astype(np.int64)
    b_step = bt["step"].astype(np.int64)
    o = np.lexsort((b_step, b_body))
    b_body, b_step = b_body[o], b_step[o]
    span = int(b_step.max()) + wmax + 2 if b_step.size else 1
    bkey = b_body * span + b_step

    # end of the run of consecutive steps each row belongs to (a body's taps can stop and
    # start again: ae_taps = "event")
    brk = np.ones(b_step.shape[0], dtype=bool)
    if b_step.size:
        brk[:-1] = (b_body[1:] != b_body[:-1]) | (b_step[1:] != b_step[:-1] + 1)
    run_of = np.cumsum(brk) - brk  # index of the run each row is in
    run_end = b_step[np.flatnonzero(brk)][run_of] if b_step.size else b_step

    def last_row(body: IntArray, lo: IntArray, hi: IntArray) -> IntArray:
        """Last step of the unbroken rows of ``body`` from step lo, at most hi (-1: no row
        at lo)."""
        j = np.searchsorted(bkey, body * span + lo, side="left")
        jj = np.minimum(j, max(b_step.size - 1, 0))
        ok = (j < b_step.size) & (b_body[jj] == body) & (b_step[jj] == lo)
        return np.where(ok, np.minimum(run_end[jj], hi), -1)

    # coverage of each crack: its bodies' rows from its step (no rows at all: taps off)
    hi = crack_step + wmax
    cov = np.minimum(last_row(bi, crack_step, hi), last_row(bj, crack_step, hi))
    cover = np.where(cov >= 0, cov, hi) if b_step.size else hi
    tlim = np.full(ne, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(tlim, crack_ev, cover)
    tlim = np.maximum(tlim, t0)
    # event bodies: (event, body) joined by its first crack of the event
    e2 = np.concatenate([crack_ev, crack_ev])
    b2 = np.concatenate([bi, bj])
    r2 = np.concatenate([rank, rank])
    c2 = np.concatenate([np.arange(nc), np.arange(nc)])
    srt = np.lexsort((r2, b2, e2))
    e2, b2, c2 = e2[srt], b2[srt], c2[srt]
    first = np.ones(e2.shape[0], dtype=bool)
    first[1:] = (e2[1:] != e2[:-1]) | (b2[1:] != b2[:-1])
    eb_ev, eb_body, eb_crack = e2[first], b2[first], c2[first]
    eb_join = crack_step[eb_crack]
    # references from the break-step rows of the joining cracks
    cols = read_rows(path, "ae_taps", [*TAP_VARS, "body"], spec["ranges"])
    crack = cols["crack"].astype(np.int64)
    keep = _member(crack, crack_rows) & (cols["offset"] == 0)
    local = np.searchsorted(crack_rows, crack[keep])
    rbody = cols["body"][keep].astype(np.int64)
    nbody = int(max(b2.max(initial=0), rbody.max(initial=0))) + 1
    eb_key = eb_crack * nbody + eb_body
    ko = np.argsort(eb_key, kind="stable")
    pos = np.searchsorted(eb_key[ko], local * nbody + rbody)
    pos = np.minimum(pos, max(eb_key.size - 1, 0))
    hit = eb_key.size > 0
    match = (eb_key[ko][pos] == local * nbody + rbody) if hit else np.zeros(local.size, bool)
    ref_eb = ko[pos][match]
    ref_rows = {
        k: cols[k][keep][match].astype(np.float64) for k in ("cx", "cy", "ref_fx", "ref_fy")
    }
    # row ranges of each event body in the sorted body rows: steps [join, tlim]
    lo_r = np.searchsorted(bkey, eb_body * span + eb_join, side="left")
    hi_r = np.searchsorted(bkey, eb_body * span + tlim[eb_ev], side="right")
    lengths = tlim - t0 + 1
    ptr = np.zeros(ne + 1, dtype=np.int64)
    np.cumsum(lengths, out=ptr[1:])
    m = np.zeros((int(ptr[-1]), 4))
    ncon = np.zeros(int(ptr[-1]), dtype=np.int64)
    held = np.zeros(ne, dtype=np.int64)
    steps_in = np.zeros(ne, dtype=np.int64)
    f64 = {k: np.ascontiguousarray(bt[k][o], dtype=np.float64) for k in BODY_ROW_VARS[2:10]}
    accumulate_body_tensors(
        eb_ev.astype(np.int64),
        eb_join.astype(np.int64),
        lo_r.astype(np.int64),
        hi_r.astype(np.int64),
        np.ascontiguousarray(ref_eb, dtype=np.int64),
        ref_rows["cx"],
        ref_rows["cy"],
        ref_rows["ref_fx"],
        ref_rows["ref_fy"],
        np.ascontiguousarray(b_step),
        f64["fx"],
        f64["fy"],
        f64["mxx"],
        f64["mxy"],
        f64["myx"],
        f64["myy"],
        f64["x"],
        f64["y"],
        np.ascontiguousarray(bt["n_contacts"][o], dtype=np.int64),
        # the event frame and the outputs, in the order of the per-contact call above
        t0,
        tlim,
        np.ascontiguousarray(xc, dtype=np.float64),
        np.ascontiguousarray(yc, dtype=np.float64),
        ptr,
        m,
        ncon,
        held,
        steps_in,
    )
    out = _close(m, ptr, t0, t1, tlim, wmax)
    out["held"] = held
    out["held_den"] = steps_in
    out["n_contacts"] = ncon[ptr[:-1] + out["peak_step"] - t0] if ne else np.zeros(0, np.int64)
    return out


# a frozen record of fields: alike in shape only to the results of analysis/magnitude_stats.py
@dataclass(frozen=True, slots=True)
class EventResult:
    """Everything the catalog is built from (see :func:`mcsflow.ae.catalog.build_catalog`)."""

    inputs: RunInputs
    config: AEConfig
    clustering: Clustering
    durations: IntArray
    per_event: dict[str, np.ndarray]


def compute_events(
    path: str | os.PathLike[str], cfg: AEConfig, mapper: Mapper = serial_map
) -> EventResult:
    """Cluster the cracks of a store and compute every event's peak moment tensor."""
    inp = load_inputs(path)
    c = inp.cracks
    dur = crack_durations(cfg, c["radius_i"], c["radius_j"], c["shear_wave_speed"], inp.timestep)
    check_window_max(cfg, dur, inp.window_max)
    ring_ptr = ring = None
    if cfg.cluster in ("contact", "distance"):
        ring_ptr, ring = contact_rings(inp, cfg, mapper)
    cl = cluster_cracks(
        c["step"],
        c["x"],
        c["y"],
        c["body_i"],
        c["body_j"],
        c["radius_i"],
        c["radius_j"],
        dur,
        cfg.cluster,
        cfg.cluster_radii,
        ring_ptr,
        ring,
    )
    n = c["step"].shape[0]
    ne = cl.start.shape[0]
    rank = np.empty(n, dtype=np.int64)
    rank[crack_order(c["step"], c["x"], c["y"])] = np.arange(n)
    cnt = np.bincount(cl.event, minlength=ne).astype(np.float64)
    xc = np.bincount(cl.event, weights=c["x"], minlength=ne) / np.maximum(cnt, 1)
    yc = np.bincount(cl.event, weights=c["y"], minlength=ne) / np.maximum(cnt, 1)
    members = np.lexsort((rank, cl.event))  # cracks grouped by event, time order inside
    mptr = np.zeros(ne + 1, dtype=np.int64)
    np.cumsum(np.bincount(cl.event, minlength=ne), out=mptr[1:])
    items = []
    e = 0
    while e < ne:
        e_hi = e
        while e_hi < ne and mptr[e_hi] - mptr[e] < cfg.cracks_per_task:
            e_hi += 1
        items.append((inp.path, _batch_spec(inp, cl, members, mptr, rank, xc, yc, e, e_hi)))
        e = e_hi
    parts = mapper(task_events, items)
    per_event: dict[str, np.ndarray] = {}
    if parts:
        per_event = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    else:
        per_event = {
            "end_step": np.zeros(0, np.int64),
            "truncated": np.zeros(0, np.int64),
            "peak_step": np.zeros(0, np.int64),
            "m0": np.zeros(0),
            "tensor": np.zeros((0, 4)),
            "eig": np.zeros((0, 2)),
            "antisym": np.zeros(0),
            "held": np.zeros(0, np.int64),
            "n_contacts": np.zeros(0, np.int64),
        }
    per_event["xc"], per_event["yc"] = xc, yc
    per_event["members"], per_event["member_ptr"] = members, mptr
    per_event["n_bodies"] = np.array(
        [
            np.unique(np.concatenate([c["body_i"][members[a:b]], c["body_j"][members[a:b]]])).size
            for a, b in zip(mptr[:-1].tolist(), mptr[1:].tolist(), strict=True)
        ],
        dtype=np.int64,
    )
    return EventResult(inp, cfg, cl, dur, per_event)


def _batch_spec(
    inp: RunInputs,
    cl: Clustering,
    members: IntArray,
    mptr: IntArray,
    rank: IntArray,
    xc: FloatArray,
    yc: FloatArray,
    e_lo: int,
    e_hi: int,
) -> dict[str, Any]:
    c = inp.cracks
    rows = members[mptr[e_lo] : mptr[e_hi]]
    srt = np.argsort(rows)
    rows_sorted = rows[srt]
    local_ev = cl.event[rows_sorted] - e_lo
    body_ranges = None
    if inp.body_steps is not None and rows_sorted.size:
        lo = int(cl.start[e_lo:e_hi].min())
        hi = int(c["step"][rows_sorted].max()) + int(inp.window_max)
        a = int(np.searchsorted(inp.body_steps, lo, side="left"))
        b = int(np.searchsorted(inp.body_steps, hi, side="right"))
        body_ranges = [(a, b)] if b > a else []
    return {
        "body_ranges": body_ranges,
        "crack_body_i": c["body_i"][rows_sorted].astype(np.int64),
        "crack_body_j": c["body_j"][rows_sorted].astype(np.int64),
        "ranges": tap_ranges(c["tap_start"][rows_sorted], c["tap_count"][rows_sorted]),
        "crack_rows": rows_sorted.astype(np.int64),
        "crack_event": local_ev.astype(np.int64),
        "crack_step": c["step"][rows_sorted].astype(np.int64),
        "crack_rank": rank[rows_sorted],
        "t0": cl.start[e_lo:e_hi].copy(),
        "t1": cl.end[e_lo:e_hi].copy(),
        "xc": xc[e_lo:e_hi].copy(),
        "yc": yc[e_lo:e_hi].copy(),
        "window_max": int(inp.window_max),
    }
