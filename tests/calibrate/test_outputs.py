"""The calibration's outputs on a synthetic ensemble (no DEM): calibrated.toml is a complete
study that loads back with the factors applied to every class, the history dataset and the
Table-3-style report hold the evaluations, and the search is reproducible."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

import mcsflow.calibrate.calibration as calib
from mcsflow.calibrate.ensemble import EnsembleResult, ensemble_dataset, summarise
from mcsflow.calibrate.parameters import BONDED, STRENGTH_FIELDS
from mcsflow.config import load_study
from mcsflow.materials import CLASS_NAMES, table_from_config

STUDY = Path(__file__).resolve().parents[2] / "workflows" / "typical_conditions.toml"
TARGETS = {"peak_stress": 4.61e6, "modulus": 1.32e9, "peak_strain": 3.5e-3}


def synthetic_member(study: Any, seed: int) -> dict[str, Any]:
    """Power-law response of the study's sand-sand modulus and tensile strength, seeded noise."""
    table = table_from_config(study.materials, study.base_dir)
    se = table["sand_sand"].emod / 1.5e9
    ss = table["sand_sand"].pb_ten_mean / 13.5e6
    rng = np.random.default_rng(seed)
    n = 1.0 + 0.01 * rng.standard_normal(3)
    sp = 4.81e6 * se**-0.26 * ss * n[0]
    e = 0.96e9 * se**0.976 * n[1]
    ep = 5.71e-3 * se**-1.22 * ss * n[2]
    strain = np.linspace(0, 1.4 * ep, 30)
    return {
        "seed": seed,
        "status": "ok",
        "store": "",
        "peak_stress": sp,
        "modulus": e,
        "peak_strain": ep,
        "cracks_tensile": 10,
        "cracks_shear": 2,
        "events": 8,
        "mw_mu": -6.0,
        "mw_sigma": 0.3,
        "b_value": 1.2,
        "wall_time": 1.0,
        "curve_strain": strain.tolist(),
        "curve_stress": (sp * np.sin(np.minimum(strain / ep, 1.0) * math.pi / 2)).tolist(),
    }


def fake_run_ensemble(study: Any, seeds: list[int], out: Path, client: Any, **kw: Any):
    recs = [synthetic_member(study, s) for s in seeds]
    ds = ensemble_dataset(recs, study)
    return EnsembleResult(out, ds, summarise(ds, out))


def run_calibration(out: Path, targets: dict[str, float], tol: float) -> calib.CalibrationResult:
    study = load_study(STUDY)
    return calib.calibrate_study(
        study, targets, out, None, scales=[0.1], seeds=3, tol=tol, max_evals=[5]
    )


@pytest.fixture
def calibrated(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> calib.CalibrationResult:
    """sigma_p and E only: the two scalings meet them exactly (to the 1 % noise)."""
    monkeypatch.setattr(calib, "run_ensemble", fake_run_ensemble)
    targets = {k: TARGETS[k] for k in ("peak_stress", "modulus")}
    return run_calibration(tmp_path / "cal", targets, tol=0.02)


@pytest.fixture
def calibrated3(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> calib.CalibrationResult:
    """All three targets: eps_p / (sigma_p / E) of the synthetic model is 1.14 x the lab's, so
    the least squares leaves about ln(1.14) / 3 = 4.4 % on each target."""
    monkeypatch.setattr(calib, "run_ensemble", fake_run_ensemble)
    return run_calibration(tmp_path / "cal3", TARGETS, tol=0.02)


def test_calibrated_study_loads_with_the_factors_on_every_class(
    calibrated: calib.CalibrationResult,
) -> None:
    out = calibrated.out
    assert calibrated.result.converged
    back = load_study(out / "calibrated.toml")
    base = load_study(STUDY)
    assert back.geometry == base.geometry and back.loading == base.loading
    t0 = table_from_config(base.materials, base.base_dir)
    t1 = table_from_config(back.materials, back.base_dir)
    fe, fs = calibrated.report["factors"]["stiffness"], calibrated.report["factors"]["strength"]
    for name in CLASS_NAMES:
        assert t1[name].emod == pytest.approx(t0[name].emod * fe, rel=1e-12)
        assert t1[name].kratio == t0[name].kratio and t1[name].friction == t0[name].friction
        if name in BONDED:
            for f in STRENGTH_FIELDS:
                assert getattr(t1[name], f) == pytest.approx(getattr(t0[name], f) * fs, rel=1e-12)
    # the power-law response above meets E at stiffness (1.32 / 0.96)^(1 / 0.976) = 1.386 and
    # then sigma_p at strength (4.61 / 4.81) * 1.386^0.26 = 1.042 (tolerance: the 2 % targets)
    assert fe == pytest.approx((1.32 / 0.96) ** (1 / 0.976), rel=0.025)
    assert fs == pytest.approx(4.61 / 4.81 * ((1.32 / 0.96) ** (1 / 0.976)) ** 0.26, rel=0.03)


def test_report_and_history_hold_the_evaluations(calibrated3: calib.CalibrationResult) -> None:
    out = calibrated3.out
    rep = json.loads((out / "calibration.json").read_text())
    hist = xr.open_zarr(out / "history.zarr", zarr_format=3, consolidated=False).load()
    n = rep["evaluations"]
    assert hist.sizes["evaluation"] == n == len(json.loads((out / "progress.json").read_text()))
    best = rep["best_evaluation"]
    names = hist.attrs["targets"].split()
    for k, row in rep["comparison"].items():
        assert row["target"] == TARGETS[k]
        assert row["mean"] == pytest.approx(float(hist["mean"][best, names.index(k)]), rel=1e-12)
        assert abs(row["rel_error"]) <= 0.06
        lo, hi = row["ci95"]
        assert lo < row["mean"] < hi
    assert rep["micro_parameters"]["sand_sand"]["emod"]["study"] == 1.5e9
    assert rep["unreachable_residual"] == pytest.approx(math.log(1.14) / 3, rel=0.3)
    text = "\n".join(calibrated3.lines())
    assert "peak_stress" in text and "calibrated factors" in text


def test_search_is_reproducible(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(calib, "run_ensemble", fake_run_ensemble)
    study = load_study(STUDY)
    runs = [
        calib.calibrate_study(
            study, TARGETS, tmp_path / f"c{i}", None, scales=[0.1], seeds=3, max_evals=[3]
        )
        for i in range(2)
    ]
    a, b = (json.loads((r.out / "calibration.json").read_text()) for r in runs)
    for rep in (a, b):
        rep.pop("wall_time_s")
        for ev in rep["evaluation_summaries"].values():
            ev.pop("out")  # the folder differs
    assert a == b


def test_bad_target_is_one_line_error() -> None:
    from mcsflow.errors import ConfigError

    with pytest.raises(ConfigError, match=r"--target peak_stres=1: expected NAME=VALUE"):
        calib.parse_target("peak_stres=1")
    with pytest.raises(ConfigError, match="VALUE > 0"):
        calib.parse_target("modulus=-3")


def test_calibration_over_paths_sees_the_specimens(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With --paths each evaluation runs seeds x paths members; the search's standard error
    is built from the specimens' means and their count, not from every member."""
    calls: list[dict[str, Any]] = []

    def fake_paths(study: Any, seeds: list[int], out: Path, client: Any, **kw: Any):
        calls.append(kw)
        recs = [
            synthetic_member(study, s * 10 + p) | {"seed": s, "path": p}
            for s in seeds
            for p in range(kw["paths"])
        ]
        ds = ensemble_dataset(recs, study)
        return EnsembleResult(out, ds, summarise(ds, out))

    monkeypatch.setattr(calib, "run_ensemble", fake_paths)
    _cli_passes_paths(tmp_path, monkeypatch, calls)
    calls.clear()
    study = load_study(STUDY)
    targets = {k: TARGETS[k] for k in ("peak_stress", "modulus")}
    res = calib.calibrate_study(
        study, targets, tmp_path / "cal", None, scales=[0.1], seeds=3, paths=2, max_evals=[2]
    )
    assert calls and all(kw["paths"] == 2 for kw in calls)
    sm = res.best.summary
    obs = calib.observation(sm, targets)
    assert obs.n == 3  # three specimens, not six members
    for k in targets:
        assert sm[k]["n"] == 6 and obs.std[k] == sm[k]["specimen_std"] != sm[k]["std"]
    assert res.report["paths"] == 2 and res.report["seeds"] == 3
    hist = xr.open_zarr(res.out / "history.zarr", zarr_format=3, consolidated=False).load()
    assert hist["members_ok"].values.tolist() == [6] * hist.sizes["evaluation"]
    assert hist["specimens_ok"].values.tolist() == [3] * hist.sizes["evaluation"]
    assert "specimens' means" in hist["std"].attrs["long_name"]
    assert "3 seeds x 2 loading paths" in res.lines()[0]
    # without paths the observation is the members' std and count, as before
    flat = fake_run_ensemble(study, [1, 2, 3], tmp_path, None).summary
    obs = calib.observation(flat, targets)
    assert obs.n == 3 and obs.std["modulus"] == flat["modulus"]["std"]
    with pytest.raises(calib.ConfigError, match="--paths"):
        calib.calibrate_study(study, targets, tmp_path / "x", None, scales=[0.1], seeds=3, paths=0)


def _cli_passes_paths(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, calls: list[Any]) -> None:
    """``mcsflow calibrate --paths 2`` reaches every evaluation's ensemble; ``--paths 0`` is a
    one-line error (exit 2) before anything starts."""
    import contextlib

    from typer.testing import CliRunner

    import mcsflow.calibrate.cluster as cluster
    from mcsflow.cli import app

    monkeypatch.setattr(cluster, "dask_client", lambda spec: contextlib.nullcontext(None))
    args = ["calibrate", str(STUDY), "--target", "peak_stress=4.61e6", "--scale", "0.1"]
    args += ["--seeds", "2", "--max-evals", "1", "--out", str(tmp_path / "cli")]
    r = CliRunner().invoke(app, [*args, "--paths", "2", "--json"])
    assert r.exit_code == 0, r.stderr
    line = json.loads(r.stdout.strip().splitlines()[-1])
    assert line["paths"] == 2 and line["seeds"] == 2 and calls[0]["paths"] == 2
    r = CliRunner().invoke(app, [*args[:-1], str(tmp_path / "bad"), "--paths", "0"])
    assert r.exit_code == 2 and "--paths" in r.stderr
    assert not (tmp_path / "bad").exists()
