"""End to end: `mcsflow report` on a tiny synthetic run store (no DEM)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mcsflow.cli import app
from mcsflow.io import open_group, validate_store
from tests.analysis.synthetic_store import E0, EPS_P, GROWTH, MW_MU, SIGMA_P, build_store

runner = CliRunner()


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    rng = np.random.default_rng(20261213)
    return build_store(tmp_path_factory.mktemp("e2e") / "run.zarr", rng=rng)


@pytest.fixture(scope="module")
def report(store: Path) -> dict:
    r = runner.invoke(app, ["report", str(store), "--json"])
    assert r.exit_code == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_summary_numbers(report: dict) -> None:
    t = report["table3"]
    assert t["peak_stress"] == pytest.approx(SIGMA_P, rel=1e-12)
    assert t["peak_strain"] == pytest.approx(EPS_P, rel=1e-12)
    u = 1.0 - 1.0 / math.sqrt(2.0)
    # history sampled every 2.5e-5 strain: linear interpolation of the 50 % crossing is off by
    # 1.8e-5 of E50 for this curve (macro_parameters on history_rows()); 1e-4 allows 5x that
    assert t["modulus_secant"] == pytest.approx(E0 / (4 * u), rel=1e-4)
    assert t["comparison"]["peak_stress"]["numerical"] == 4.80e6
    g = report["crack_growth"]
    assert g["status"] == "ok"
    assert g["d"] == pytest.approx(GROWTH["d"], rel=0.01)  # counts rounded to integers
    assert g["r2"] > 0.999
    assert report["mw"]["mu"] == pytest.approx(MW_MU, abs=0.05)
    assert [p["name"] for p in report["points"]] == [*"ABCDE", "peak", "final"]
    assert report["points"][5]["strain"] == pytest.approx(EPS_P)
    assert report["forces"]["C"]["max"] == 3000.0
    by_step = sorted(
        zip([p["step"] for p in report["points"]], report["cloud_maps"]["events"], strict=True)
    )
    counts = [c for _, c in by_step]
    assert counts == sorted(counts) and counts[-1] > counts[0]  # events accumulate with step
    assert report["ae_status"] == "ok"


def test_figures_written(store: Path, report: dict) -> None:
    out = Path(report["report_dir"])
    assert out == store.with_name("run.zarr.report")
    expected = {
        "stress_strain.png",
        "crack_growth.png",
        "mw_histogram.png",
        "gutenberg_richter.png",
        "summary.json",
    }
    expected |= {f"force_chains_{p}.png" for p in [*"ABCDE", "peak", "final"]}
    expected |= {f"mw_cloud_{p}.png" for p in [*"BCDE", "peak", "final"]}
    names = {p.name for p in out.iterdir()}
    assert expected <= names
    for name in expected - {"summary.json"}:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert json.loads((out / "summary.json").read_text())["table3"] == report["table3"]


def test_analysis_group_in_store(store: Path, report: dict) -> None:
    ds = open_group(store, "analysis").load()
    assert float(ds["peak_stress"]) == report["table3"]["peak_stress"]
    assert float(ds["growth_d"]) == pytest.approx(report["crack_growth"]["d"])
    assert int(ds["n_events"]) == report["mw"]["n"]
    assert ds["mw_map"].shape[0] == 7
    assert ds["peak_stress"].attrs["units"] == "Pa"
    assert ds.attrs["points"] == "A B C D E peak final"
    problems = [p for p in validate_store(store, strict=False) if p.startswith("analysis")]
    assert problems == []


def test_second_report_with_vtk(store: Path, report: dict, tmp_path: Path) -> None:
    """A second report replaces the analysis group; --vtk writes a .pvd of every snapshot."""
    args = ["report", str(store), "--out", str(tmp_path), "--vtk"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.stderr
    assert "sigma_p 4.83 MPa" in r.stdout
    assert (tmp_path / "summary.json").is_file()
    assert float(open_group(store, "analysis")["peak_stress"]) == report["table3"]["peak_stress"]
    try:
        import pyvista  # noqa: F401
    except ImportError:
        assert "needs the optional extra pyvista" in r.stderr
        return
    pvd = tmp_path / "vtk" / "snapshots.pvd"
    text = pvd.read_text()
    assert text.count("<DataSet") == 14  # 7 snapshots x (discs, contacts)
    assert (tmp_path / "vtk" / "contacts_peak.vtp").stat().st_size > 1000


def test_no_events_skips_ae(tmp_path: Path) -> None:
    """Also no snapshots: points come from history, no force-chain figures."""
    p = build_store(
        tmp_path / "run.zarr", rng=np.random.default_rng(3), events=None, snapshots=False
    )
    r = runner.invoke(app, ["report", str(p), "--out", str(tmp_path / "rep"), "--json"])
    assert r.exit_code == 0, r.stderr
    notes = [ln for ln in r.stderr.splitlines() if ln.startswith("note:")]
    assert len(notes) == 1 and "no events group" in notes[0]
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert "mw" not in s and s["table3"]["peak_stress"] == pytest.approx(SIGMA_P)
    assert not list((tmp_path / "rep").glob("mw_*.png"))
    assert not list((tmp_path / "rep").glob("force_chains_*.png"))
    assert [q["step"] for q in s["points"]] == [2000, 4000, 6000, 6800, 7200]
    assert not any(q["snapshot"] for q in s["points"])
    ds = open_group(p, "analysis").load()
    assert int(ds["n_events"]) == 0 and np.isnan(float(ds["gauss_mu"]))
    assert [x for x in validate_store(p, strict=False) if x.startswith("analysis")] == []


def test_bad_inputs_exit_2_one_line(tmp_path: Path) -> None:
    incomplete = build_store(
        tmp_path / "inc.zarr",
        rng=np.random.default_rng(4),
        events=None,
        snapshots=False,
        complete=False,
    )
    plain = tmp_path / "plain"
    plain.mkdir()
    cases = [
        (tmp_path / "missing.zarr", "no such run store"),
        (plain, "not a run store"),
        (incomplete, "not complete"),
    ]
    for path, needle in cases:
        r = runner.invoke(app, ["report", str(path)])
        assert r.exit_code == 2, (path, r.stdout, r.stderr)
        assert r.stderr.count("\n") == 1 and needle in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
    r = runner.invoke(app, ["report", str(incomplete), "--map-method", "cubic"])
    assert r.exit_code == 2 and "--map-method" in r.stderr
