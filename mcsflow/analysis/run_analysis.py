"""Section 4 of the paper on a finished run store: every analysis the store supports.

:func:`analyse_store` opens the store (read only), checks that it is a complete run, and
computes Table 3 (:mod:`.macro`), the eq 22 fit (:mod:`.crack_growth`), the monitoring points
(:mod:`.points`), force-chain statistics at each point with a snapshot (:mod:`.force_chains`)
and, if the store has an ``events`` group (``mcsflow analyse``), the Mw statistics
(:mod:`.magnitude_stats`) and the Mw cloud maps (:mod:`.cloud_maps`).
:func:`analysis_dataset` turns the result into the ``analysis`` group (registry
``data_schemas/variables/analysis.toml``); :func:`write_analysis` writes it atomically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from mcsflow.analysis import reference
from mcsflow.analysis.cloud_maps import Method, cloud_maps, specimen_extent
from mcsflow.analysis.crack_growth import GrowthFit, cumulative_cracks, fit_growth
from mcsflow.analysis.force_chains import ForceSegments, ForceStats, force_segments, force_stats
from mcsflow.analysis.macro import MacroParameters, table3
from mcsflow.analysis.magnitude_stats import (
    GutenbergRichter,
    MwHistogram,
    b_value,
    catalog_note,
    mw_histogram,
)
from mcsflow.analysis.points import MonitoringPoint, monitoring_points
from mcsflow.errors import InputFileError
from mcsflow.io import open_run, write_group_atomic

EVENT_VARS = ("start_step", "x", "y", "mw")
MODULUS_DEFINITION = (
    "modulus_secant: secant from the origin at 50 % of sigma_p (headline E); modulus_tangent: "
    "least-squares slope of the pre-peak samples with stress in 40-60 % of sigma_p; "
    "modulus_peak_secant: sigma_p / eps_p"
)


@dataclass(slots=True)
class RunAnalysis:
    """Everything :func:`analyse_store` found; ``notes`` lists what was skipped and why."""

    path: Path
    history: xr.Dataset
    macro: MacroParameters
    growth: GrowthFit
    growth_step: np.ndarray
    growth_cracks: np.ndarray
    points: list[MonitoringPoint]
    segments: dict[str, ForceSegments]
    forces: dict[str, ForceStats]
    events: xr.Dataset | None
    histogram: MwHistogram | None
    gutenberg_richter: GutenbergRichter | None
    maps: xr.Dataset | None
    ae_status: str
    bin_width: float
    cracks: xr.Dataset | None = None
    extent: tuple[float, float, float, float] | None = None
    notes: list[str] = field(default_factory=list)

    def cracks_until(self, step: int) -> np.ndarray:
        """Crack points (n, 2) [m] with step <= ``step`` (empty without a cracks group)."""
        if self.cracks is None or step < 0:
            return np.zeros((0, 2))
        sel = np.asarray(self.cracks["step"].values) <= step
        return np.column_stack([self.cracks["x"].values[sel], self.cracks["y"].values[sel]])

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary of all numbers, with the paper's values beside them."""
        h = self.history
        out: dict[str, Any] = {
            "store": str(self.path),
            "table3": {
                **self.macro.as_dict(),
                "modulus_definition": MODULUS_DEFINITION,
                "comparison": self.macro.comparison(),
            },
            "cracks": {
                "tensile": int(h["cracks_tensile"].values[-1]) if h.sizes["sample"] else 0,
                "shear": int(h["cracks_shear"].values[-1]) if h.sizes["sample"] else 0,
            },
            "crack_growth": self.growth.as_dict(),
            "points": [
                {
                    "name": p.name,
                    "target_strain": p.target_strain,
                    "step": p.step,
                    "strain": p.strain,
                    "stress": p.stress,
                    "snapshot": p.has_snapshot,
                }
                for p in self.points
            ],
            "forces": {k: v.as_dict() for k, v in self.forces.items()},
            "forces_paper": dict(reference.FORCES),
            "ae_status": self.ae_status,
            "notes": list(self.notes),
        }
        if self.histogram is not None:
            out["mw"] = self.histogram.as_dict()
        if self.gutenberg_richter is not None:
            out["gutenberg_richter"] = self.gutenberg_richter.as_dict()
        if self.maps is not None:
            out["cloud_maps"] = {
                "points": self.maps.attrs["points"].split(),
                "events": self.maps["map_events"].values.tolist(),
                "method": self.maps.attrs["map_method"].split(","),
                "grid": [int(self.maps.sizes["grid_y"]), int(self.maps.sizes["grid_x"])],
            }
        return json_clean(out)


def json_clean(obj: Any) -> Any:
    """NaN/inf -> None and numpy scalars -> Python, so ``json.dumps`` writes valid JSON."""
    if isinstance(obj, dict):
        return {str(k): json_clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def open_finished_run(path: str | Path) -> xr.DataTree:
    """Open a run store for analysis; one-line :class:`InputFileError` if it cannot be used.

    Refuses a missing path, a folder that is not an mcsflow run store, a run that did not
    finish (root attr ``complete`` false) and a store without ``history`` rows.
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such run store")
    if not (p / "zarr.json").is_file():
        raise InputFileError(f"{p}: not a run store (no zarr.json)")
    tree = open_run(p)
    if "mcsflow_schema_version" not in tree.attrs:
        raise InputFileError(f"{p}: not an mcsflow run store (root attr mcsflow_schema_version)")
    if tree.attrs.get("complete") is not True:
        raise InputFileError(
            f"{p}: run is not complete (root attr complete = false); finish it with "
            "`mcsflow run ... --resume`"
        )
    if "history" not in tree.children or tree["history"].sizes.get("sample", 0) < 2:
        raise InputFileError(f"{p}: group 'history' missing or with fewer than 2 rows")
    return tree


def _events(tree: xr.DataTree) -> tuple[xr.Dataset | None, str]:
    if "events" not in tree.children:
        return None, "no events group (run `mcsflow analyse` first): AE statistics skipped"
    ev = tree["events"].to_dataset().load()
    missing = [v for v in EVENT_VARS if v not in ev]
    if missing:
        return None, f"events group lacks {missing}: AE statistics skipped"
    return ev, "ok"


def analyse_store(
    path: str | Path,
    *,
    bin_width: float = 0.2,
    map_nx: int = 50,
    map_method: Method = "linear",
    growth_stop_step: int | None = None,
) -> RunAnalysis:
    """Run every section-4 analysis the store supports (see the module docstring).

    Parameters
    ----------
    path:
        A finished run store.
    bin_width:
        Mw histogram bin width (Fig 8).
    map_nx:
        Cloud-map cells across the specimen width (rows follow the aspect ratio).
    map_method:
        Cloud-map interpolation (:func:`mcsflow.analysis.cloud_maps.interpolate_mw`).
    growth_stop_step:
        Fit eq 22 only to samples with step <= this (default: the whole record).
    """
    tree = open_finished_run(path)
    notes: list[str] = []
    history = tree["history"].to_dataset().load()
    macro = table3(history)
    step, total = cumulative_cracks(history)
    keep = step <= growth_stop_step if growth_stop_step is not None else slice(None)
    growth = fit_growth(step[keep], total[keep])
    if growth.status != "ok":
        notes.append(f"crack growth fit: {growth.status}")
    points = monitoring_points(tree)
    segments: dict[str, ForceSegments] = {}
    forces: dict[str, ForceStats] = {}
    snaps = tree["snapshots"].children if "snapshots" in tree.children else {}
    for p in points:
        if p.name in snaps:
            seg = force_segments(snaps[p.name].to_dataset().load(), p.name)
            segments[p.name] = seg
            forces[p.name] = force_stats(seg)
        else:
            notes.append(f"point {p.name}: no snapshot, force chains skipped")
    cracks = None
    if "cracks" in tree.children and all(v in tree["cracks"] for v in ("step", "x", "y", "mode")):
        cracks = tree["cracks"].to_dataset()[["step", "x", "y", "mode"]].load()
    try:
        extent: tuple[float, float, float, float] | None = specimen_extent(tree)
    except ValueError as err:
        extent = None
        notes.append(f"specimen extent unknown: {err}")
    events, ae_status = _events(tree)
    hist = gr = maps = None
    if events is None:
        notes.append(ae_status)
    else:
        hist = mw_histogram(events["mw"].values, bin_width=bin_width)
        gr = b_value(events["mw"].values)
        trunc = events["truncated"].values if "truncated" in events else None
        notes.append(catalog_note(trunc, events["mw"].values))
        if extent is not None:
            maps = cloud_maps(events, points, extent, nx=map_nx, method=map_method)
        else:
            notes.append("cloud maps skipped: specimen extent unknown")
        if hist.status != "ok":
            notes.append(f"Mw histogram: {hist.status}")
        if gr.status != "ok":
            notes.append(f"b-value: {gr.status}")
    return RunAnalysis(
        path=Path(path),
        history=history,
        macro=macro,
        growth=growth,
        growth_step=step,
        growth_cracks=total,
        points=points,
        segments=segments,
        forces=forces,
        events=events,
        histogram=hist,
        gutenberg_richter=gr,
        maps=maps,
        ae_status=ae_status,
        bin_width=bin_width,
        cracks=cracks,
        extent=extent,
        notes=notes,
    )


def _f(v: float) -> np.ndarray:
    return np.asarray(v, dtype=np.float64)


def _i(v: int) -> np.ndarray:
    return np.asarray(v, dtype=np.int64)


def analysis_dataset(res: RunAnalysis) -> xr.Dataset:
    """The ``analysis`` group of a result (every registry variable; NaN/0/empty if absent)."""
    m, g, h = res.macro, res.growth, res.history
    nan = math.nan
    data: dict[str, Any] = {
        "peak_stress": _f(m.peak_stress),
        "peak_strain": _f(m.peak_strain),
        "peak_step": _i(m.peak_step),
        "strain_50": _f(m.strain_50),
        "modulus_secant": _f(m.modulus_secant),
        "modulus_tangent": _f(m.modulus_tangent),
        "modulus_peak_secant": _f(m.modulus_peak_secant),
        "cracks_tensile": _i(int(h["cracks_tensile"].values[-1])),
        "cracks_shear": _i(int(h["cracks_shear"].values[-1])),
        "growth_a": _f(g.a),
        "growth_b": _f(g.B),
        "growth_d": _f(g.d),
        "growth_r2": _f(g.r2),
        "growth_n": _i(g.n_points),
    }
    hist, gr = res.histogram, res.gutenberg_richter
    data.update(
        {
            "n_events": _i(hist.n if hist else 0),
            "mw_mean": _f(hist.mean if hist else nan),
            "mw_std": _f(hist.std if hist else nan),
            "mw_min": _f(hist.mw_min if hist else nan),
            "mw_max": _f(hist.mw_max if hist else nan),
            "gauss_mu": _f(hist.mu if hist else nan),
            "gauss_sigma": _f(hist.sigma if hist else nan),
            "gauss_r2": _f(hist.r2 if hist else nan),
            "mw_mode_low": _f(hist.mode_low if hist else nan),
            "mw_mode_high": _f(hist.mode_high if hist else nan),
            "gr_a": _f(gr.a if gr else nan),
            "gr_b": _f(gr.b if gr else nan),
            "gr_b_err": _f(gr.b_err if gr else nan),
            "gr_mc": _f(gr.mc if gr else nan),
            "gr_n": _i(gr.n_above if gr else 0),
        }
    )
    centres = hist.centres if hist and hist.n else np.zeros(0)
    data["mw_bin_center"] = (("mw_bin",), centres.astype(np.float64))
    data["mw_count"] = (
        ("mw_bin",),
        (hist.counts if hist and hist.n else np.zeros(0)).astype(np.int64),
    )
    data["mw_density"] = (
        ("mw_bin",),
        (hist.density if hist and hist.n else np.zeros(0)).astype(np.float64),
    )
    pts = res.points
    data["point_target_strain"] = (("point",), np.array([p.target_strain for p in pts]))
    data["point_step"] = (("point",), np.array([p.step for p in pts], dtype=np.int64))
    data["point_strain"] = (("point",), np.array([p.strain for p in pts], dtype=np.float64))
    data["point_stress"] = (("point",), np.array([p.stress for p in pts], dtype=np.float64))
    fs = [res.forces.get(p.name) for p in pts]
    data["force_n"] = (("point",), np.array([s.n_contacts if s else 0 for s in fs], np.int64))
    data["force_mean"] = (("point",), np.array([s.mean if s else nan for s in fs], np.float64))
    data["force_max"] = (("point",), np.array([s.max if s else nan for s in fs], np.float64))
    data["force_share_band"] = (
        ("point",),
        np.array([s.share_band if s else nan for s in fs], np.float64),
    )
    coords: dict[str, Any] = {}
    if res.maps is not None:
        data["map_events"] = (("point",), res.maps["map_events"].values.astype(np.int64))
        data["mw_map"] = (("point", "grid_y", "grid_x"), res.maps["mw_map"].values)
        coords = {
            "grid_x": ("grid_x", res.maps["grid_x"].values),
            "grid_y": ("grid_y", res.maps["grid_y"].values),
        }
        map_method = res.maps.attrs["map_method"]
    else:
        data["map_events"] = (("point",), np.zeros(len(pts), dtype=np.int64))
        data["mw_map"] = (("point", "grid_y", "grid_x"), np.zeros((len(pts), 0, 0)))
        coords = {"grid_x": ("grid_x", np.zeros(0)), "grid_y": ("grid_y", np.zeros(0))}
        map_method = "none"
    ds = xr.Dataset(
        {k: v if isinstance(v, tuple) else ((), v) for k, v in data.items()}, coords=coords
    )
    ds.attrs = {
        "points": " ".join(p.name for p in pts),
        "ae_status": res.ae_status,
        "growth_status": res.growth.status,
        "modulus_definition": MODULUS_DEFINITION,
        "map_method": map_method,
        "mw_bin_width": float(res.bin_width),
    }
    return ds


def write_analysis(res: RunAnalysis) -> xr.Dataset:
    """Write the ``analysis`` group into the run store (atomic replace); returns it."""
    ds = analysis_dataset(res)
    write_group_atomic(res.path, "analysis", ds)
    return ds
