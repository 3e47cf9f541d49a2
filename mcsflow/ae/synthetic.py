"""Synthetic run stores in the layout of ``docs/store-layout.md`` (``cracks`` + ``ae_taps``,
and ``ae_body_taps`` in layout 3), and transformed copies of real ones.

For tests with known answers and for the benchmarks; no engine involved.  Stores are written in
layout 2 (body ids ``cracks.body_i/body_j``, ``ae_taps.body/other_body``, ``cracks.bond_energy``;
per-contact taps at every offset) unless ``layout=1`` asks for the older one without body ids,
or body taps are given (layout 3).  :func:`renumber_store` and :func:`move_store` copy a store
with its discs renumbered, or the whole model rotated and translated.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import xarray as xr
import zarr

from mcsflow import __version__
from mcsflow.registry import apply_attrs

FloatArray = npt.NDArray[np.float64]


@dataclass(slots=True)
class Contact:
    """One contact of a source disc: force on ``source`` and contact point per offset 0..W.

    ``force`` and ``point`` have shape (W + 1, 2) [N, m]; ``ref`` (2,) the force just before
    the break [N] (0 for a contact that forms during the window).  ``other`` is a disc index or
    -1 - wall index.  Rows are written for offsets ``start`` .. W (a contact formed at offset
    ``start``).  ``body`` / ``other_body``: body ids (default: the disc ids, free discs).
    """

    source: int
    other: int
    ref: tuple[float, float]
    force: FloatArray
    point: FloatArray
    start: int = 0
    body: int | None = None
    other_body: int | None = None


@dataclass(slots=True)
class StoreBuilder:
    """Accumulates cracks with their tapped contacts and writes a run store."""

    window_max: int
    timestep: float = 1e-8
    layout: int = 2
    cracks: list[dict[str, float | int]] = field(default_factory=list)
    contacts: list[list[Contact]] = field(default_factory=list)
    last: list[int] = field(default_factory=list)

    def add_crack(
        self,
        step: int,
        x: float,
        y: float,
        disc_i: int,
        disc_j: int,
        contacts: list[Contact],
        *,
        mode: int = 1,
        radius_i: float = 1e-4,
        radius_j: float = 1e-4,
        shear_wave_speed: float = 492.0,
        bond_energy: float = 1e-6,
        body_i: int | None = None,
        body_j: int | None = None,
        last: int | None = None,
    ) -> int:
        """Add one crack (row index returned); every contact needs W_max + 1 offsets.

        ``last``: the taps stop at this offset (a crack near the end of the run); default W_max.
        """
        for c in contacts:
            if c.force.shape != (self.window_max + 1, 2) or c.point.shape != c.force.shape:
                raise ValueError("contact force/point must have shape (window_max + 1, 2)")
        self.cracks.append(
            {
                "step": step,
                "x": x,
                "y": y,
                "disc_i": disc_i,
                "disc_j": disc_j,
                "mode": mode,
                "radius_i": radius_i,
                "radius_j": radius_j,
                "shear_wave_speed": shear_wave_speed,
                "bond_energy": bond_energy,
                "body_i": disc_i if body_i is None else body_i,
                "body_j": disc_j if body_j is None else body_j,
            }
        )
        self.contacts.append(contacts)
        self.last.append(self.window_max if last is None else last)
        return len(self.cracks) - 1

    def write(self, path: str | os.PathLike[str], ae: dict[str, object] | None = None) -> None:
        """Write the store (root attrs, ``cracks``, ``ae_taps``) with ``committed_rows``."""
        n = len(self.cracks)
        cols = {k: np.array([c[k] for c in self.cracks]) for k in self.cracks[0]} if n else {}
        rows: dict[str, list[np.ndarray]] = {k: [] for k in _TAP_KEYS}
        counts = np.zeros(n, dtype=np.int64)
        for k, cs in enumerate(self.contacts):
            for c in cs:
                offs = np.arange(c.start, self.last[k] + 1, dtype=np.int32)
                nr = offs.size
                counts[k] += nr
                rows["crack"].append(np.full(nr, k, np.int64))
                rows["source"].append(np.full(nr, c.source, np.int64))
                rows["other"].append(np.full(nr, c.other, np.int64))
                rows["body"].append(np.full(nr, c.source if c.body is None else c.body))
                ob = c.other if c.other_body is None else c.other_body
                rows["other_body"].append(np.full(nr, ob, np.int64))
                rows["offset"].append(offs)
                rows["fx"].append(c.force[offs, 0])
                rows["fy"].append(c.force[offs, 1])
                rows["cx"].append(c.point[offs, 0])
                rows["cy"].append(c.point[offs, 1])
                rows["ref_fx"].append(np.full(nr, c.ref[0]))
                rows["ref_fy"].append(np.full(nr, c.ref[1]))
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        taps = {k: _cat(v, _TAP_KEYS[k]) for k, v in rows.items()}
        step = cols.get("step", np.zeros(0)).astype(np.int64)
        cracks = {
            "step": step,
            "time": step * self.timestep,
            "x": cols.get("x", np.zeros(0)).astype(np.float64),
            "y": cols.get("y", np.zeros(0)).astype(np.float64),
            "bond": np.arange(n, dtype=np.int64),
            "disc_i": cols.get("disc_i", np.zeros(0)).astype(np.int64),
            "disc_j": cols.get("disc_j", np.zeros(0)).astype(np.int64),
            "mode": cols.get("mode", np.zeros(0)).astype(np.int8),
            "bond_class": np.zeros(n, np.int8),
            "fn": np.zeros(n),
            "fs": np.zeros(n),
            "moment": np.zeros(n),
            "radius_i": cols.get("radius_i", np.zeros(0)).astype(np.float64),
            "radius_j": cols.get("radius_j", np.zeros(0)).astype(np.float64),
            "shear_wave_speed": cols.get("shear_wave_speed", np.zeros(0)).astype(np.float64),
            "bond_energy": cols.get("bond_energy", np.zeros(0)).astype(np.float64),
            "body_i": cols.get("body_i", np.zeros(0)).astype(np.int64),
            "body_j": cols.get("body_j", np.zeros(0)).astype(np.int64),
            "tap_start": starts if n else np.zeros(0, np.int64),
            "tap_count": counts if n else np.zeros(0, np.int64),
        }
        if self.layout == 1:
            for k in ("body_i", "body_j", "bond_energy"):
                del cracks[k]
            for k in ("body", "other_body"):
                del taps[k]
        write_store(path, cracks, taps, self.window_max, self.timestep, ae=ae)


_TAP_KEYS: dict[str, type] = {
    "crack": np.int64,
    "source": np.int64,
    "other": np.int64,
    "body": np.int64,
    "other_body": np.int64,
    "offset": np.int32,
    "fx": np.float64,
    "fy": np.float64,
    "cx": np.float64,
    "cy": np.float64,
    "ref_fx": np.float64,
    "ref_fy": np.float64,
}


def _cat(parts: list[np.ndarray], dtype: type) -> np.ndarray:
    return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype)


def write_store(
    path: str | os.PathLike[str],
    cracks: dict[str, np.ndarray],
    taps: dict[str, np.ndarray],
    window_max: int,
    timestep: float,
    *,
    ae: dict[str, object] | None = None,
    chunk: int = 1 << 20,
    body_taps: dict[str, np.ndarray] | None = None,
) -> None:
    """Write a minimal run store: root attrs (with ``config.ae``), ``cracks`` and ``ae_taps``
    (and ``ae_body_taps`` when ``body_taps`` is given: layout 3)."""
    root = zarr.open_group(str(path), mode="w", zarr_format=3)
    version = "3.0" if body_taps is not None else "2.0" if "body_i" in cracks else "1.0"
    root.attrs.update(
        {
            "mcsflow_schema_version": version,
            "mcsflow_version": __version__,
            "config": json.dumps({"ae": ae or {}}),
            "package_versions": json.dumps({"numpy": np.__version__, "zarr": zarr.__version__}),
            "git_revision": "synthetic",
            "seed": 0,
            "complete": True,
            "created_utc": "1970-01-01T00:00:00Z",
        }
    )
    ncr = int(cracks["step"].shape[0])
    ds_c = xr.Dataset({k: (("crack",), v) for k, v in cracks.items()})
    ds_c = apply_attrs(ds_c, "cracks", strict=False)
    ds_c.attrs.update({"committed_rows": ncr, "row_dim": "crack"})
    ntap = int(taps["crack"].shape[0])
    ds_t = xr.Dataset({k: (("tap",), v) for k, v in taps.items()})
    ds_t.attrs.update({"window_max": int(window_max), "timestep": float(timestep)})
    ds_t = apply_attrs(ds_t, "ae_taps", strict=False)
    ds_t.attrs.update({"committed_rows": ntap, "row_dim": "tap"})
    enc_c = {k: {"chunks": (max(1, min(ncr, chunk)),)} for k in cracks}
    enc_t = {k: {"chunks": (max(1, min(ntap, chunk)),)} for k in taps}
    ds_c.to_zarr(
        str(path), group="cracks", mode="w", zarr_format=3, consolidated=False, encoding=enc_c
    )
    ds_t.to_zarr(
        str(path), group="ae_taps", mode="w", zarr_format=3, consolidated=False, encoding=enc_t
    )
    if body_taps is not None:
        nb = int(body_taps["step"].shape[0])
        ds_b = xr.Dataset({k: (("body_tap",), v) for k, v in body_taps.items()})
        ds_b = apply_attrs(ds_b, "ae_body_taps", strict=False)
        ds_b.attrs.update({"committed_rows": nb, "row_dim": "body_tap"})
        enc_b = {k: {"chunks": (max(1, min(nb, chunk)),)} for k in body_taps}
        ds_b.to_zarr(
            str(path), group="ae_body_taps", mode="w", zarr_format=3, consolidated=False,
            encoding=enc_b,
        )  # fmt: skip


def random_store(
    path: str | os.PathLike[str],
    n_cracks: int,
    window_max: int,
    *,
    contacts_per_crack: int = 8,
    seed: int = 0,
    spacing: float = 60.0,
    timestep: float | None = None,
    ae: dict[str, object] | None = None,
) -> None:
    """A realistic-sized store: ``n_cracks`` with ``contacts_per_crack`` × (W_max + 1) taps each.

    Cracks arrive as a Poisson process (mean ``spacing`` steps); about a third of them re-use a
    source disc of the previous crack, so events cluster.  Forces are a reference of ~500 N plus
    a ramp and noise of a few percent; vectorised, so 1e7 rows take seconds.  The default
    ``timestep`` makes the largest shear-wave window (R = 0.15 mm, V_s = 492 m/s) 0.8 W_max.
    """
    if timestep is None:
        timestep = 2.0 * 1.5e-4 / (0.5 * 492.0) / (0.8 * max(window_max, 1))
    rng = np.random.default_rng(seed)
    w1 = window_max + 1
    nc = contacts_per_crack
    step = np.cumsum(rng.exponential(spacing, n_cracks)).astype(np.int64)
    n_disc = 200_000
    disc_i = rng.integers(0, n_disc, n_cracks)
    reuse = rng.random(n_cracks) < 0.33
    disc_i[1:][reuse[1:]] = disc_i[:-1][reuse[1:]] + 1
    disc_i %= n_disc
    disc_j = (disc_i + 1 + rng.integers(0, 3, n_cracks)) % n_disc
    x = 0.05 * (disc_i % 450) / 450.0
    y = 0.1 * (disc_i // 450) / 450.0
    radius = rng.uniform(5e-5, 1.5e-4, (n_cracks, 2))
    half = nc // 2
    # contacts: half on disc_i (first partner disc_j), half on disc_j (first partner disc_i)
    src = np.empty((n_cracks, nc), np.int64)
    oth = np.empty((n_cracks, nc), np.int64)
    src[:, :half] = disc_i[:, None]
    src[:, half:] = disc_j[:, None]
    # distinct partners per source disc (one contact per disc pair, as in the engine)
    slot = np.arange(nc) % half
    oth[:, :] = (src + 2 + 5 * slot + rng.integers(0, 5, (n_cracks, nc))) % n_disc
    oth[:, 0] = disc_j
    oth[:, half] = disc_i
    ang = rng.uniform(0.0, 2.0 * np.pi, (n_cracks, nc))
    rr = radius[:, :1] * rng.uniform(0.8, 1.2, (n_cracks, nc))
    px = x[:, None] + rr * np.cos(ang)
    py = y[:, None] + rr * np.sin(ang)
    ref = rng.normal(0.0, 500.0, (n_cracks, nc, 2))
    ramp = rng.normal(0.0, 50.0, (n_cracks, nc, 2))
    frac = np.arange(w1) / max(window_max, 1)
    shape = (n_cracks, nc, w1)
    fx = ref[..., :1] + ramp[..., :1] * frac + rng.normal(0.0, 5.0, shape)
    fy = ref[..., 1:] + ramp[..., 1:] * frac + rng.normal(0.0, 5.0, shape)
    taps = {
        "crack": np.repeat(np.arange(n_cracks, dtype=np.int64), nc * w1),
        "source": np.repeat(src.ravel(), w1),
        "other": np.repeat(oth.ravel(), w1),
        "body": np.repeat(src.ravel(), w1),
        "other_body": np.repeat(oth.ravel(), w1),
        "offset": np.tile(np.arange(w1, dtype=np.int32), n_cracks * nc),
        "fx": fx.ravel(),
        "fy": fy.ravel(),
        "cx": np.repeat(px.ravel(), w1),
        "cy": np.repeat(py.ravel(), w1),
        "ref_fx": np.repeat(ref[..., 0].ravel(), w1),
        "ref_fy": np.repeat(ref[..., 1].ravel(), w1),
    }
    count = np.full(n_cracks, nc * w1, np.int64)
    cracks = {
        "step": step,
        "time": step * timestep,
        "x": x,
        "y": y,
        "bond": np.arange(n_cracks, dtype=np.int64),
        "disc_i": disc_i.astype(np.int64),
        "disc_j": disc_j.astype(np.int64),
        "mode": rng.integers(1, 3, n_cracks).astype(np.int8),
        "bond_class": rng.integers(0, 3, n_cracks).astype(np.int8),
        "fn": rng.normal(0.0, 100.0, n_cracks),
        "fs": rng.normal(0.0, 100.0, n_cracks),
        "moment": np.zeros(n_cracks),
        "radius_i": radius[:, 0].copy(),
        "radius_j": radius[:, 1].copy(),
        "shear_wave_speed": np.full(n_cracks, 492.0),
        "bond_energy": rng.uniform(1e-7, 1e-5, n_cracks),
        "body_i": disc_i.astype(np.int64),
        "body_j": disc_j.astype(np.int64),
        "tap_start": np.arange(n_cracks, dtype=np.int64) * nc * w1,
        "tap_count": count,
    }
    write_store(path, cracks, taps, window_max, timestep, ae=ae)


def _read_all(src: str | os.PathLike[str], group: str) -> dict[str, np.ndarray] | None:
    from mcsflow.ae.store import open_group, read_rows

    if not os.path.isfile(os.path.join(os.fspath(src), group, "zarr.json")):
        return None
    ds = open_group(src, group)
    dim = {"cracks": "crack", "ae_taps": "tap", "ae_body_taps": "body_tap"}[group]
    return read_rows(src, group, list(ds.data_vars), [(0, int(ds.sizes.get(dim, 0)))])


def _store_meta(src: str | os.PathLike[str]) -> tuple[int, float, dict[str, object]]:
    from mcsflow.ae.store import open_group

    attrs = open_group(src, "ae_taps").attrs
    raw = zarr.open_group(str(src), mode="r").attrs.get("config", "{}")
    ae = json.loads(raw).get("ae", {}) if isinstance(raw, str) else {}
    return int(attrs["window_max"]), float(attrs["timestep"]), ae


def renumber_store(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    seed: int,
    n_disc: int,
    n_clump: int,
) -> npt.NDArray[np.int64]:
    """Copy a store (layout 2 or 3) with the model renumbered; returns new -> old crack row.

    * disc ids: a random permutation of 0..n_disc-1 (walls, -1 - wall, unchanged);
    * body ids: free discs follow their disc; crystal bodies (n_disc + clump) get a random
      permutation of the clump ids;
    * each crack's two discs (and bodies, radii) swapped with probability 1/2;
    * cracks of one step put in a random order (a renumbering of the bonds), ``ae_taps.crack``
      and ``tap_start`` remapped, and the rows of each crack shuffled;
    * body-tap rows: bodies renumbered, rows of each step shuffled (step order kept).
    """
    rng = np.random.default_rng(seed)
    cr = _read_all(src, "cracks")
    tp = _read_all(src, "ae_taps")
    bt = _read_all(src, "ae_body_taps")
    assert cr is not None and tp is not None
    nc = int(cr["step"].shape[0])
    perm = rng.permutation(n_disc)
    cperm = rng.permutation(max(n_clump, 1))

    def pd(d: np.ndarray) -> np.ndarray:
        return np.where(d >= 0, perm[np.clip(d, 0, n_disc - 1)], d)

    def pb(b: np.ndarray) -> np.ndarray:
        c = np.clip(b - n_disc, 0, max(n_clump - 1, 0))
        return np.where(b >= n_disc, n_disc + cperm[c], pd(b))

    order = np.lexsort((rng.random(nc), cr["step"]))  # new row k <- old row order[k]
    new_of_old = np.empty(nc, np.int64)
    new_of_old[order] = np.arange(nc)
    out = {k: v[order].copy() for k, v in cr.items()}
    swap = rng.random(nc) < 0.5
    for a, b in (("disc_i", "disc_j"), ("body_i", "body_j"), ("radius_i", "radius_j")):
        ai, bj = out[a].copy(), out[b].copy()
        out[a], out[b] = np.where(swap, bj, ai), np.where(swap, ai, bj)
    out["disc_i"], out["disc_j"] = pd(out["disc_i"]), pd(out["disc_j"])
    out["body_i"], out["body_j"] = pb(out["body_i"]), pb(out["body_j"])
    rows = []
    for old in order.tolist():
        s, c = int(cr["tap_start"][old]), int(cr["tap_count"][old])
        rows.append(s + rng.permutation(c))
    idx = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    taps = {k: v[idx].copy() for k, v in tp.items()}
    taps["crack"] = new_of_old[taps["crack"]]
    taps["source"], taps["other"] = pd(taps["source"]), pd(taps["other"])
    taps["body"], taps["other_body"] = pb(taps["body"]), pb(taps["other_body"])
    out["tap_count"] = cr["tap_count"][order].copy()
    out["tap_start"] = np.concatenate([[0], np.cumsum(out["tap_count"])[:-1]]).astype(np.int64)
    body = None
    if bt is not None:
        bo = np.lexsort((rng.random(bt["step"].shape[0]), bt["step"]))
        body = {k: v[bo].copy() for k, v in bt.items()}
        body["body"] = pb(body["body"])
    wmax, dt, ae = _store_meta(src)
    write_store(dst, out, taps, wmax, dt, ae=ae, body_taps=body)
    return order


def move_store(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    angle: float,
    shift: tuple[float, float],
) -> None:
    """Copy a store (layout 2 or 3) with the whole model rotated by ``angle`` [rad] about the
    origin and translated by ``shift`` [m]: points x -> Q x + shift, forces f -> Q f, first
    moments T -> Q T Q^T."""
    q = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    cr = _read_all(src, "cracks")
    tp = _read_all(src, "ae_taps")
    bt = _read_all(src, "ae_body_taps")
    assert cr is not None and tp is not None

    def vec(d: dict[str, np.ndarray], a: str, b: str, point: bool) -> None:
        v = q @ np.stack([d[a], d[b]])
        if point:
            v += np.asarray(shift)[:, None]
        d[a], d[b] = v[0].copy(), v[1].copy()

    vec(cr, "x", "y", True)
    vec(tp, "cx", "cy", True)
    vec(tp, "fx", "fy", False)
    vec(tp, "ref_fx", "ref_fy", False)
    if bt is not None:
        vec(bt, "x", "y", True)
        vec(bt, "fx", "fy", False)
        t = np.stack(
            [np.stack([bt["mxx"], bt["mxy"]], -1), np.stack([bt["myx"], bt["myy"]], -1)], 1
        )
        t = q @ t @ q.T
        bt["mxx"], bt["mxy"] = t[:, 0, 0].copy(), t[:, 0, 1].copy()
        bt["myx"], bt["myy"] = t[:, 1, 0].copy(), t[:, 1, 1].copy()
    wmax, dt, ae = _store_meta(src)
    write_store(dst, cr, tp, wmax, dt, ae=ae, body_taps=bt)
