"""Synthetic run stores in the layout of ``docs/store-layout.md`` (``cracks`` + ``ae_taps``).

For tests with known answers and for the benchmark; no engine involved.  Stores are written in
layout 2 (body ids ``cracks.body_i/body_j``, ``ae_taps.body/other_body``, ``cracks.bond_energy``)
unless ``layout=1`` asks for the older one without body ids.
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
) -> None:
    """Write a minimal run store: root attrs (with ``config.ae``), ``cracks`` and ``ae_taps``."""
    root = zarr.open_group(str(path), mode="w", zarr_format=3)
    root.attrs.update(
        {
            "mcsflow_schema_version": "2.0" if "body_i" in cracks else "1.0",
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
