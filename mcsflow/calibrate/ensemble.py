"""Seed ensembles on Dask: K realisations of one study, each a complete, analysed run store.

Member ``seed`` lives in ``DIR/seed-<seed>.zarr`` with its record ``DIR/seed-<seed>.zarr.json``
(see :mod:`mcsflow.calibrate.member`). With ``paths`` P > 1 every seed is run on P loading
paths (``study.perturbation`` p0 … p0 + P − 1, p0 the study's own; see
:mod:`mcsflow.specimen.perturb`): path p ≥ 1 of a seed lives in
``DIR/seed-<seed>-path-<p>.zarr``, and the summary also gives the spread between the paths of
one specimen (``path_spread``). Members already finished are read back, not rerun; the others
go to the Dask workers as one task each, retried ``retries`` times on an exception (the
scheduler's ``allowed-failures`` covers a worker that dies). A member that still fails is kept
in the dataset with status ``failed`` (code 1) and its error (attr ``errors``); the statistics
use the members that finished.

Outputs: ``DIR/ensemble.zarr`` (one row per member along dimension ``member``, plus the
members' stress-strain curves on a common strain grid), ``DIR/ensemble.json`` (the summary) and
``DIR/ensemble_band.png`` (the stress-strain band).
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from mcsflow.analysis.run_analysis import json_clean
from mcsflow.calibrate.member import read_record, run_member
from mcsflow.calibrate.stats import describe, describe_grouped, pooled_within
from mcsflow.config.study import Study

MemberFn = Callable[..., dict[str, Any]]
Log = Callable[[str], None]

#: variables of the ensemble dataset: name -> (units, long name)
VARIABLES: dict[str, tuple[str, str]] = {
    "peak_stress": ("Pa", "peak axial stress sigma_p"),
    "modulus": ("Pa", "secant modulus at 50 % of sigma_p (E50)"),
    "peak_strain": ("1", "axial strain at the peak eps_p"),
    "cracks_tensile": ("1", "tensile cracks at the end of the run"),
    "cracks_shear": ("1", "shear cracks at the end of the run"),
    "events": ("1", "AE events"),
    "mw_mu": ("1", "mean of the Gaussian fitted to the Mw histogram"),
    "mw_sigma": ("1", "standard deviation of the Gaussian fitted to the Mw histogram"),
    "b_value": ("1", "Gutenberg-Richter b-value (Aki maximum likelihood)"),
    "wall_time": ("s", "wall time of the member's run and analysis"),
}
HEADLINE = ("peak_stress", "modulus", "peak_strain")
STATUS = ("ok", "failed")  # codes of the ``status`` variable (CF flag_values / flag_meanings)
GRID_POINTS = 201


@dataclass(slots=True)
class EnsembleResult:
    """The dataset, the JSON-ready summary and where they were written."""

    out: Path
    dataset: xr.Dataset
    summary: dict[str, Any]

    def means(self) -> dict[str, float]:
        """Ensemble means of the headline numbers (NaN without finished members)."""
        return {k: float(self.summary[k]["mean"] or math.nan) for k in HEADLINE}

    def lines(self) -> list[str]:
        """The printed table: mean, std and 95 % interval of every quantity."""
        s = self.summary
        head = f"{s['ok']} of {s['members']} members finished"
        if s["reused"]:
            head += f" ({s['reused']} read back from an earlier run)"
        out = [head]
        for f in s["failed"]:
            where = f" path {f['path']}" if f.get("path") else ""
            out.append(f"  seed {f['seed']}{where} failed: {f['error']}")
        scale = {"Pa": 1e-6, "1": 1.0, "s": 1.0}
        unit = {"peak_stress": "MPa", "modulus": "MPa", "peak_strain": "1"}
        out.append(f"  {'quantity':<15}{'mean':>12}{'std':>12}{'95 % interval of the mean':>30}")
        if s.get("path_spread"):
            k = s["peak_stress"].get("specimens", 0)
            out.append(f"  (mean and interval from the means of the {k} specimens' paths)")
        for name, (u, _) in VARIABLES.items():
            d = s[name]
            k = scale[u]

            def fmt(v: float | None, k: float = k) -> str:
                return "-" if v is None else f"{v * k:.4g}"

            lo, hi = d["ci95"]
            label = f"{name} [{unit.get(name, u)}]"
            out.append(
                f"  {label:<15}{fmt(d['mean']):>12}{fmt(d['std']):>12}"
                f"{'[' + fmt(lo) + ', ' + fmt(hi) + ']':>30}"
            )
        spread = s.get("path_spread")
        if spread:
            n = max(d["groups"] for d in spread.values())
            out.append(f"  spread between the loading paths of one specimen ({n} specimens):")
            for name, d in spread.items():
                k = scale[VARIABLES[name][0]]
                std = "-" if d["std"] is None else f"{d['std'] * k:.4g}"
                label = f"{name} [{unit.get(name, VARIABLES[name][0])}]"
                out.append(f"  {label:<15}{std:>24}")
        return out


def member_store(out: Path, seed: int, path: int = 0) -> Path:
    """The run store of member ``seed`` (loading path ``path``) in ensemble folder ``out``."""
    tail = f"-path-{int(path)}" if path else ""
    return out / f"seed-{int(seed)}{tail}.zarr"


def members_for(study: Study, seeds: Sequence[int], paths: int = 1) -> list[tuple[int, int]]:
    """The (seed, path) of every member: each seed on paths p0 … p0 + paths − 1, where p0 is
    the study's ``study.perturbation`` (0: the specimen as built)."""
    p0 = int(study.study.perturbation)
    return [(int(s), p0 + k) for s in seeds for k in range(int(paths))]


def path_study(study: Study, path: int) -> Study:
    """``study`` on loading path ``path`` (``study.perturbation``)."""
    if path == study.study.perturbation:
        return study
    return study.with_overrides(**{"study.perturbation": int(path)})


def seeds_for(study: Study, k: int, first: int | None = None) -> list[int]:
    """The K member seeds: ``first`` (default the study's seed), ``first + 1``, ..."""
    base = study.study.seed if first is None else first
    return [int(base) + i for i in range(k)]


def finished_members(
    study: Study, seeds: Sequence[int], out: Path, paths: int = 1
) -> dict[tuple[int, int], dict[str, Any]]:
    """The members of ``seeds`` × ``paths`` (:func:`members_for`) whose run store in ``out``
    holds a finished record of this study, seed and path (``member.read_record``), keyed by
    (seed, path). A rerun of an ensemble reads these back instead of running them."""
    found: dict[tuple[int, int], dict[str, Any]] = {}
    for seed, path in members_for(study, seeds, paths):
        rec = read_record(member_store(out, seed, path), path_study(study, path), seed)
        if rec is not None:
            found[seed, path] = rec
    return found


def run_ensemble(
    study: Study,
    seeds: Sequence[int],
    out: Path,
    client: Any,
    *,
    paths: int = 1,
    threads: int = 1,
    retries: int = 2,
    member_fn: MemberFn = run_member,
    log: Log = lambda s: None,
    figure: bool = True,
    finished: dict[tuple[int, int], dict[str, Any]] | None = None,
) -> EnsembleResult:
    """Run the members of ``seeds`` (each on ``paths`` loading paths, :func:`members_for`) on
    ``client`` (a ``distributed.Client``) into ``out``.

    ``finished`` is what :func:`finished_members` returned for the same arguments, when the
    caller has read it already (to decide whether a cluster is needed); by default it is read
    here. ``client`` may be None when every member is finished."""
    from dask.distributed import as_completed

    out.mkdir(parents=True, exist_ok=True)
    members = members_for(study, seeds, paths)
    if finished is None:
        finished = finished_members(study, seeds, out, paths)
    records = {m: rec | {"reused": True} for m, rec in finished.items()}
    futures = {}
    for seed, path in members:
        if (seed, path) in records:
            continue
        if client is None:
            raise ValueError(f"no Dask client, and member seed {seed} path {path} is not finished")
        store = str(member_store(out, seed, path))
        member = path_study(study, path)
        fut = client.submit(
            member_fn, member, int(seed), store, threads, pure=False, retries=retries
        )
        futures[fut] = (seed, path)

    def name(seed: int, path: int) -> str:
        return f"seed {seed} path {path}" if paths > 1 else f"seed {seed}"

    if records:
        done_names = ", ".join(name(*m) for m in sorted(records))
        log(f"{len(records)} finished member(s) read back: {done_names}")
    if futures:
        log(f"running {len(futures)} member(s) on Dask ({threads} numba thread(s) each)")
    for fut in as_completed(list(futures)) if futures else ():
        seed, path = futures[fut]
        try:
            rec = fut.result()
            records[seed, path] = dict(rec) | {"path": int(path)}
            log(
                f"{name(seed, path)}: sigma_p {rec['peak_stress'] / 1e6:.3f} MPa, "
                f"E50 {rec['modulus'] / 1e9:.3f} GPa, eps_p {rec['peak_strain'] * 1e3:.3f} "
                f"per mille ({rec['wall_time']:.0f} s)"
            )
        except Exception as err:
            msg = f"{type(err).__name__}: {err}".splitlines()[0][:300]
            records[seed, path] = {
                "seed": int(seed),
                "path": int(path),
                "status": "failed",
                "error": msg,
            }
            log(f"{name(seed, path)}: failed after {retries} retries: {msg}")
    ordered = [records[m] for m in members]
    ds = ensemble_dataset(ordered, study)
    summary = summarise(ds, out)
    summary["reused"] = sum(1 for r in ordered if r.get("reused"))
    _write_zarr(ds, out / "ensemble.zarr")
    (out / "ensemble.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    if figure and summary["ok"]:
        from mcsflow.calibrate.figures import band_figure

        band_figure(ds, out / "ensemble_band.png")
    return EnsembleResult(out, ds, summary)


def _grid(records: list[dict[str, Any]]) -> np.ndarray:
    ends = [max(r["curve_strain"]) for r in records if r.get("curve_strain")]
    top = max(ends) if ends else 0.0
    return np.linspace(0.0, top, GRID_POINTS)


def ensemble_dataset(records: list[dict[str, Any]], study: Study) -> xr.Dataset:
    """One row per member (``member`` dimension) and the curves on a common strain grid."""
    n = len(records)
    ok = [r for r in records if r.get("status") == "ok"]
    grid = _grid(ok)
    data: dict[str, Any] = {}
    for name, (units, long_name) in VARIABLES.items():
        col = np.array([float(r.get(name, math.nan)) for r in records], dtype=np.float64)
        data[name] = ("member", col, {"units": units, "long_name": long_name})
    curves = np.full((n, grid.size), np.nan)
    for i, r in enumerate(records):
        if r.get("status") == "ok" and r.get("curve_strain"):
            e = np.asarray(r["curve_strain"], dtype=np.float64)
            s = np.asarray(r["curve_stress"], dtype=np.float64)
            curves[i] = np.interp(grid, e, s, left=np.nan, right=np.nan)
            curves[i, grid < e.min()] = np.nan
    data["stress_curve"] = (
        ("member", "strain"),
        curves,
        {"units": "Pa", "long_name": "axial stress of the member on the common strain grid"},
    )
    data["seed"] = ("member", np.array([int(r["seed"]) for r in records], dtype=np.int64))
    data["path"] = (
        "member",
        np.array([int(r.get("path", 0)) for r in records], dtype=np.int64),
        {"long_name": "loading path of the specimen (study.perturbation; 0: as built)"},
    )
    data["status"] = (
        "member",
        np.array([STATUS.index(r.get("status", "failed")) for r in records], dtype=np.int8),
        {
            "long_name": "member status",
            "flag_values": list(range(len(STATUS))),
            "flag_meanings": " ".join(STATUS),
        },
    )
    ds = xr.Dataset(
        data,
        coords={
            "member": ("member", np.arange(n, dtype=np.int64)),
            "strain": ("strain", grid, {"units": "1", "long_name": "axial strain"}),
        },
    )
    ds.attrs = {
        "study": study.study.name,
        "scale": float(study.geometry.scale),
        "config": study.to_json(),
        "members": n,
        "ok": len(ok),
        "std_definition": "sample standard deviation (ddof = 1) over the finished members",
        "ci95_definition": "Student-t 95 % confidence interval of the ensemble mean",
        # JSON text: {member key: one-line error} of the members that failed
        "errors": json.dumps(
            {
                _key(r["seed"], r.get("path", 0)): str(r.get("error", ""))
                for r in records
                if r.get("status") != "ok"
            }
        ),
    }
    return ds


def _key(seed: int, path: int) -> str:
    """A member's key in the ``errors`` attribute: the seed, or ``seed/path`` for a path ≥ 1."""
    return f"{int(seed)}/{int(path)}" if path else str(int(seed))


def summarise(ds: xr.Dataset, out: Path | None = None) -> dict[str, Any]:
    """JSON-ready summary: member counts, failures, and mean/std/ci95 of every quantity
    (:func:`~mcsflow.calibrate.stats.describe`).

    With several loading paths of one seed the paths of a seed share their specimen, so they
    are not independent members: the mean and its ci95 come from the seeds' means, with
    ``specimens`` and ``specimen_std`` beside them
    (:func:`~mcsflow.calibrate.stats.describe_grouped`), and ``path_spread`` gives the pooled
    standard deviation between the paths of one specimen
    (:func:`~mcsflow.calibrate.stats.pooled_within`)."""
    ok = ds["status"].values == STATUS.index("ok")
    errors = json.loads(ds.attrs.get("errors", "{}"))
    path = ds["path"].values if "path" in ds else np.zeros(ds.sizes["member"], np.int64)
    summary: dict[str, Any] = {
        "out": str(out) if out is not None else None,
        "scale": float(ds.attrs.get("scale", math.nan)),
        "members": int(ds.sizes["member"]),
        "ok": int(ok.sum()),
        "reused": 0,
        "seeds": [int(s) for s in ds["seed"].values],
        "paths": [int(p) for p in path],
        "failed": [
            {"seed": int(s), "path": int(p), "error": errors.get(_key(s, p), "")}
            for s, p, good in zip(ds["seed"].values, path, ok, strict=True)
            if not good
        ],
    }
    seeds = ds["seed"].values[ok]
    grouped = len(set(path.tolist())) > 1
    for name in VARIABLES:
        v = ds[name].values[ok]
        summary[name] = describe_grouped(v, seeds) if grouped else describe(v)
    if grouped:
        summary["path_spread"] = {k: pooled_within(ds[k].values[ok], seeds) for k in HEADLINE}
    return json_clean(summary)


def _write_zarr(ds: xr.Dataset, path: Path) -> None:
    """Write ``ds`` as a Zarr v3 store, replacing an older one only once the new one is whole."""
    tmp = path.with_name(path.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    ds.to_zarr(tmp, mode="w", zarr_format=3, consolidated=False)
    shutil.rmtree(path, ignore_errors=True)
    tmp.rename(path)


def open_ensemble(path: Path) -> xr.Dataset:
    """Read an ``ensemble.zarr`` back (loaded into memory)."""
    return xr.open_zarr(path, zarr_format=3, consolidated=False).load()
