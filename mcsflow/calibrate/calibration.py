"""Calibration of a study against lab targets: each evaluation a seed ensemble on Dask.

Layout of the output folder ``DIR``:

- ``evals/NN-scale-S/``: evaluation NN, an ensemble folder (``seed-<k>.zarr`` members,
  ``ensemble.zarr``, ``ensemble.json``, ``ensemble_band.png``) and ``parameters.json``;
- ``progress.json``: every evaluation so far (rewritten after each one);
- ``history.zarr``: the search history (one row per evaluation);
- ``calibration.json``: targets, what the best evaluation reached (mean, std, 95 % interval),
  the calibrated factors and micro-parameters beside the study's, the fitted sensitivities;
- ``calibrated.toml``: the calibrated study (``mcsflow run`` accepts it).

Every evaluation uses the same member seeds. Rerunning the same command reuses every finished
member, so an interrupted calibration continues where it stopped (the search is deterministic
given the measured ensembles); an evaluation folder whose ``parameters.json`` differs from the
new proposal is replaced.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from mcsflow.analysis.run_analysis import json_clean
from mcsflow.calibrate.ensemble import (
    VARIABLES,
    EnsembleResult,
    _write_zarr,
    run_ensemble,
    seeds_for,
)
from mcsflow.calibrate.parameters import (
    BONDED,
    STRENGTH_FIELDS,
    ShapeParameter,
    apply_parameters,
    study_value,
)
from mcsflow.calibrate.search import Observation, SearchConfig, SearchResult, search
from mcsflow.calibrate.study_toml import write_study
from mcsflow.config.study import Study
from mcsflow.errors import ConfigError, RunError
from mcsflow.materials import CLASS_NAMES, table_from_config

TARGET_NAMES = ("peak_stress", "modulus", "peak_strain")
Log = Callable[[str], None]


def parse_target(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` (SI units) -> (name, value); one-line :class:`ConfigError` otherwise."""
    name, sep, value = text.partition("=")
    name = name.strip()
    try:
        v = float(value)
    except ValueError:
        v = math.nan
    if not sep or name not in VARIABLES or not (math.isfinite(v) and v > 0):
        raise ConfigError(
            f"--target {text}: expected NAME=VALUE with VALUE > 0 and NAME one of "
            f"{', '.join(VARIABLES)}"
        )
    return name, v


@dataclass(slots=True)
class CalibrationResult:
    """The search, the best evaluation's ensemble, the calibrated study and the report."""

    out: Path
    result: SearchResult
    best: EnsembleResult
    study: Study
    report: dict[str, Any]

    def lines(self) -> list[str]:
        """Table-3-style comparison: target, reached mean ± std, 95 % interval, error."""
        r = self.report
        out = [
            f"calibration: {r['evaluations']} evaluations of {r['seeds']} seeds{_paths_text(r)} "
            f"({r['message']}); best: evaluation {r['best_evaluation']} at scale {r['scale']:g}",
            f"  {'target':<12}{'lab':>11}{'reached mean':>14}{'std':>10}"
            f"{'95 % interval':>22}{'error':>9}",
        ]
        unit = {"peak_stress": (1e-6, "MPa"), "modulus": (1e-9, "GPa"), "peak_strain": (1e3, "‰")}
        for name, row in r["comparison"].items():
            k, u = unit.get(name, (1.0, ""))
            lo, hi = row["ci95"]

            def f(v: float | None, k: float = k) -> str:
                return "-" if v is None else f"{v * k:.3f}"

            out.append(
                f"  {name:<12}{f(row['target']):>8} {u:<3}{f(row['mean']):>13}"
                f"{f(row['std']):>10}{'[' + f(lo) + ', ' + f(hi) + ']':>22}"
                f"{100 * row['rel_error']:>+8.1f}%"
            )
        fac = ", ".join(f"{k} x {v:.4f}" for k, v in r["factors"].items())
        out.append(f"  calibrated factors: {fac}")
        for k, v in r["shape"].items():
            out.append(f"  {k} = {v:.6g}")
        return out


def _paths_text(report: dict[str, Any]) -> str:
    """`` x P loading paths`` for a calibration with paths, else empty."""
    p = int(report.get("paths", 1))
    return f" x {p} loading paths" if p > 1 else ""


def _params_json(scale: float, factors: dict[str, float], shape: dict[str, float]) -> str:
    return json.dumps(
        {"scale": scale, "factors": factors, "shape": shape}, sort_keys=True, indent=1
    )


def calibrate_study(
    study: Study,
    targets: dict[str, float],
    out: Path,
    client: Any,
    *,
    scales: Sequence[float],
    seeds: int,
    paths: int = 1,
    first_seed: int | None = None,
    scalings: Sequence[str] = ("stiffness", "strength"),
    shape: Sequence[ShapeParameter] = (),
    tol: float = 0.03,
    max_evals: Sequence[int] = (4,),
    threads: int = 1,
    retries: int = 2,
    log: Log = lambda s: None,
) -> CalibrationResult:
    """Search the scalings (and shape parameters) until the ensemble means meet ``targets``.

    Each evaluation is an ensemble of ``seeds`` specimens, each on ``paths`` loading paths
    (``study.perturbation``). With paths, a target's mean is the mean of the specimens' means
    and its standard error comes from the spread between the specimens
    (:func:`~mcsflow.calibrate.stats.describe_grouped`)."""
    if paths < 1:
        raise ConfigError(f"--paths {paths}: expected at least 1")
    if not targets:
        raise ConfigError("give at least one --target NAME=VALUE")
    if not scales:
        raise ConfigError("give at least one --scale")
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    member_seeds = seeds_for(study, seeds, first_seed)
    shape_start = [(p.key, p.low, p.high, study_value(study, p.key)) for p in shape]
    for key, lo, hi, v in shape_start:
        if not lo <= v <= hi:
            raise ConfigError(f"--vary {key}: the study's value {v:g} is outside [{lo:g}, {hi:g}]")
    cfg = SearchConfig(
        targets=dict(targets),
        scalings=tuple(scalings),
        shape=shape_start,
        levels=len(scales),
        tol=tol,
        max_evals=tuple(max_evals),
    )
    ensembles: dict[int, EnsembleResult] = {}
    progress: list[dict[str, Any]] = []  # DIR/progress.json, rewritten after every evaluation

    def evaluate(
        level: int, factors: dict[str, float], shp: dict[str, float], index: int
    ) -> Observation:
        scale = float(scales[level])
        folder = out / "evals" / f"{index:02d}-scale-{scale:g}"
        params = _params_json(scale, factors, shp)
        pfile = folder / "parameters.json"
        if pfile.is_file() and pfile.read_text(encoding="utf-8") != params:
            shutil.rmtree(folder)
        folder.mkdir(parents=True, exist_ok=True)
        pfile.write_text(params, encoding="utf-8")
        s = apply_parameters(study.with_overrides(**{"geometry.scale": scale}), factors, shp)
        log(
            f"evaluation {index}: scale {scale:g}, "
            + ", ".join(f"{k} x {v:.4f}" for k, v in factors.items())
            + "".join(f", {k} = {v:.4g}" for k, v in shp.items())
        )
        res = run_ensemble(
            s, member_seeds, folder, client, paths=paths, threads=threads, retries=retries, log=log
        )
        if res.summary["ok"] == 0:
            raise RunError(f"{folder}: every member failed; see {folder / 'ensemble.json'}")
        ensembles[index] = res
        sm = res.summary
        progress.append(
            {"evaluation": index, "scale": scale, "factors": factors, "shape": shp}
            | {k: sm[k] for k in targets}
            | {"ok": sm["ok"], "failed": sm["failed"], "folder": str(folder)}
        )
        (out / "progress.json").write_text(
            json.dumps(json_clean(progress), indent=1) + "\n", encoding="utf-8"
        )
        return observation(sm, targets)

    result = search(cfg, evaluate, log)
    best = result.best
    factors = {s: math.exp(v) for s, v in zip(cfg.scalings, best.x, strict=True)}
    shp = {p.key: float(t) for p, t in zip(shape, best.theta, strict=True)}
    calibrated = apply_parameters(study, factors, shp)
    seconds = time.perf_counter() - t0
    report = _report(
        study, calibrated, targets, result, ensembles, scales, member_seeds, factors, shp, seconds
    ) | {"paths": int(paths)}
    (out / "calibration.json").write_text(
        json.dumps(json_clean(report), indent=1) + "\n", encoding="utf-8"
    )
    _write_zarr(history_dataset(result, scales, cfg, ensembles), out / "history.zarr")
    header = _header(report, study)
    write_study(calibrated, out / "calibrated.toml", header)
    return CalibrationResult(out, result, ensembles[best.index], calibrated, json_clean(report))


def observation(summary: dict[str, Any], targets: Iterable[str]) -> Observation:
    """What the search sees of one evaluation's ensemble summary: the mean of every target and
    the spread and count its standard error is built from. For independent members these are
    the members' std and count; for members grouped by specimen (loading paths) the std of the
    specimens' means and the number of specimens, since the paths of one specimen are not
    independent draws."""
    nan = math.nan
    grouped = _grouped(summary)
    mean, std = {}, {}
    n = int(summary["ok"])
    for k in targets:
        d = summary[k]
        if grouped:
            sd = d["specimen_std"]
            n = min(n, int(d["specimens"]))
        else:
            sd = d["std"]
        mean[k] = d["mean"] if d["mean"] is not None else nan
        std[k] = sd if sd is not None else nan
    return Observation(mean=mean, std=std, n=n)


def _grouped(summary: dict[str, Any]) -> bool:
    """Whether an ensemble summary has loading paths, i.e. its statistics are over specimens
    (:func:`~mcsflow.calibrate.ensemble.summarise` then adds ``path_spread``)."""
    return "path_spread" in summary


def micro_parameters(study: Study) -> dict[str, dict[str, float]]:
    """Moduli and bond strengths per contact class of a study [Pa]."""
    table = table_from_config(study.materials, study.base_dir)
    out: dict[str, dict[str, float]] = {}
    for name, row in zip(CLASS_NAMES, table.classes, strict=True):
        out[name] = {"emod": row.emod}
        if name in BONDED:
            out[name] |= {f: getattr(row, f) for f in STRENGTH_FIELDS}
    return out


def _report(
    study: Study,
    calibrated: Study,
    targets: dict[str, float],
    result: SearchResult,
    ensembles: dict[int, EnsembleResult],
    scales: Sequence[float],
    seeds: list[int],
    factors: dict[str, float],
    shape: dict[str, float],
    seconds: float,
) -> dict[str, Any]:
    best = ensembles[result.best.index].summary
    comparison = {}
    for k, v in targets.items():
        d = best[k]
        comparison[k] = {
            "target": v,
            "mean": d["mean"],
            "std": d["std"],
            "ci95": d["ci95"],
            "n": d["n"],
            "rel_error": (d["mean"] / v - 1.0) if d["mean"] is not None else None,
        }
    before, after = micro_parameters(study), micro_parameters(calibrated)
    names = list(targets)
    return {
        "study": study.study.name,
        "targets": dict(targets),
        "scale": float(scales[result.best.level]),
        "scales": [float(s) for s in scales],
        "seeds": len(seeds),
        "member_seeds": seeds,
        "evaluations": len(result.records),
        "best_evaluation": result.best.index,
        "converged": result.converged,
        "message": result.message,
        "comparison": comparison,
        "factors": factors,
        "shape": shape,
        "micro_parameters": {
            c: {f: {"study": before[c][f], "calibrated": after[c][f]} for f in before[c]}
            for c in before
        },
        "jacobian": {
            "rows": names,
            "columns": list(factors),
            "values": result.jacobian.tolist(),
            "meaning": "d ln(target) / d ln(factor), fitted to every evaluation",
        },
        "unreachable_residual": result.unreachable,
        "wall_time_s": seconds,
        "evaluation_summaries": {str(i): e.summary for i, e in sorted(ensembles.items())},
    }


def _header(report: dict[str, Any], study: Study) -> str:
    lines = [
        f"{study.study.name}: calibrated by `mcsflow calibrate`",
        f"ensemble of {report['seeds']} seeds{_paths_text(report)} at scale {report['scale']:g}, "
        f"evaluation {report['best_evaluation']} of {report['evaluations']}:",
    ]
    for k, row in report["comparison"].items():
        std = row["std"] if row["std"] is not None else math.nan
        lines.append(
            f"  {k}: target {row['target']:.4g}, reached {row['mean']:.4g} ± {std:.2g} "
            f"({100 * row['rel_error']:+.1f} %)"
        )
    lines.append(
        "factors on the moduli / bond strengths of the original study: "
        + ", ".join(f"{k} x {v:.4f}" for k, v in report["factors"].items())
    )
    return "\n".join(lines)


def history_dataset(
    result: SearchResult,
    scales: Sequence[float],
    cfg: SearchConfig,
    ensembles: dict[int, EnsembleResult],
) -> xr.Dataset:
    """The search history: one row per evaluation (dimension ``evaluation``)."""
    recs = result.records
    names = list(cfg.targets)
    n = len(recs)
    mean = np.array([[r.obs.mean[t] for t in names] for r in recs]).reshape(n, len(names))
    std = np.array([[r.obs.std[t] for t in names] for r in recs]).reshape(n, len(names))
    tgt = np.array([cfg.targets[t] for t in names])
    shape_keys = [s[0] for s in cfg.shape]
    grouped = any(_grouped(ensembles[r.index].summary) for r in recs)
    std_name = (
        "std of the specimens' means (SI units; every specimen on its loading paths)"
        if grouped
        else "ensemble std (SI units)"
    )
    ok = np.array([int(ensembles[r.index].summary["ok"]) for r in recs], dtype=np.int64)
    specimens = np.array([r.obs.n for r in recs], dtype=np.int64)  # the observation's count
    ds = xr.Dataset(
        {
            "level": ("evaluation", np.array([r.level for r in recs], dtype=np.int64)),
            "scale": ("evaluation", np.array([scales[r.level] for r in recs], dtype=np.float64)),
            "shape_phase": (
                "evaluation",
                np.array([r.phase == "shape" for r in recs], dtype=np.int8),
                {"long_name": "1: a shape-stage evaluation, 0: a scaling step"},
            ),
            "factor": (
                ("evaluation", "scaling"),
                np.exp(np.array([r.x for r in recs]).reshape(n, len(cfg.scalings))),
                {"units": "1", "long_name": "factor on the study's values"},
            ),
            "shape_value": (
                ("evaluation", "shape"),
                np.array([r.theta for r in recs], dtype=np.float64).reshape(n, len(shape_keys)),
            ),
            "mean": (("evaluation", "target"), mean, {"long_name": "ensemble mean (SI units)"}),
            "std": (("evaluation", "target"), std, {"long_name": std_name}),
            "rel_error": (("evaluation", "target"), mean / tgt - 1.0, {"units": "1"}),
            "members_ok": ("evaluation", ok),
            **({"specimens_ok": ("evaluation", specimens)} if grouped else {}),
            "target_value": ("target", tgt),
            "jacobian": (("target", "scaling"), result.jacobian),
            "wall_time": (
                "evaluation",
                np.array(
                    [
                        float(ensembles[r.index].summary["wall_time"]["mean"] or math.nan)
                        for r in recs
                    ]
                ),
                {"units": "s", "long_name": "mean wall time of a member"},
            ),
        },
        coords={
            "evaluation": np.arange(n, dtype=np.int64),
            "scaling": np.arange(len(cfg.scalings), dtype=np.int64),
            "target": np.arange(len(names), dtype=np.int64),
            "shape": np.arange(len(shape_keys), dtype=np.int64),
        },
    )
    # names as attrs (Zarr v3 has no stable string data type yet)
    ds.attrs = {
        "best_evaluation": int(result.best.index),
        "message": result.message,
        "scalings": " ".join(cfg.scalings),
        "targets": " ".join(names),
        "shape_keys": " ".join(shape_keys),
        "scales": json.dumps([float(s) for s in scales]),
    }
    return ds
