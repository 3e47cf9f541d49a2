"""End to end: `mcsflow report` on a tiny synthetic run store (no DEM).

The full report (every figure, ``--vtk``) is the session's one report of the synthetic store
(``synthetic_report`` in ``tests/conftest.py``, also read by ``tests/workflows``); the engine's
own store goes through ``analyse`` and ``report --json`` in ``tests/run/test_cli_run.py``.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mcsflow.cli import app
from mcsflow.io import open_group, validate_store
from tests.analysis.synthetic_store import (
    E0,
    EPS_P,
    GROWTH,
    MW_MU,
    SIGMA_P,
    build_store,
    lattice,
)
from tests.conftest import SyntheticReport

runner = CliRunner()
POINTS = [*"ABCDE", "peak", "final"]


@pytest.fixture(scope="module")
def store(synthetic_report: SyntheticReport) -> Path:
    return synthetic_report.store


@pytest.fixture(scope="module")
def report(synthetic_report: SyntheticReport) -> dict:
    return synthetic_report.summary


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
    assert [p["name"] for p in report["points"]] == POINTS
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
    expected |= {f"force_chains_{p}.png" for p in POINTS}
    expected |= {f"mw_cloud_{p}.png" for p in [*"BCDE", "peak", "final"]}
    names = {p.name for p in out.iterdir()}
    assert expected <= names
    for name in expected - {"summary.json"}:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert set(report["figures"]) == {n for n in names if n.endswith(".png")}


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


def test_text_summary_and_vtk(synthetic_report: SyntheticReport) -> None:
    """Without --json the report prints its paragraph; --vtk writes a .pvd of every snapshot
    whose files hold the snapshot's discs and its force segments (a wall contact included,
    the zero-force contact left out)."""
    assert f"sigma_p {SIGMA_P / 1e6:.3g} MPa" in synthetic_report.stdout  # 4.83 MPa
    try:
        import pyvista
    except ImportError:
        assert "needs the optional extra pyvista" in synthetic_report.stderr
        return
    vtk = synthetic_report.out / "vtk"
    text = (vtk / "snapshots.pvd").read_text()
    assert text.count("<DataSet") == 2 * len(POINTS)  # (discs, contacts) per snapshot
    for name in POINTS:
        assert f'file="discs_{name}.vtp"' in text and f'file="contacts_{name}.vtp"' in text
    discs, contacts = lattice()
    d = pyvista.read(vtk / "discs_peak.vtp")
    np.testing.assert_array_equal(d.points[:, 0], discs["x"])
    np.testing.assert_array_equal(d.point_data["radius"], discs["r"])
    c = pyvista.read(vtk / "contacts_peak.vtp")
    f = np.hypot(contacts["fx"], contacts["fy"])
    assert c.n_cells == int(np.sum(f > 0))  # one line per contact that carries a force
    np.testing.assert_allclose(np.sort(c.cell_data["force"]), np.sort(f[f > 0]), rtol=1e-12)


def test_second_analysis_replaces_the_group(
    synthetic_report: SyntheticReport, tmp_path: Path
) -> None:
    """A second analysis replaces the analysis group the report wrote (here with another
    cloud-map grid: the group read back has the new grid, not the report's 50 cells)."""
    from mcsflow.analysis import analyse_store, write_analysis

    store = tmp_path / "run.zarr"
    shutil.copytree(synthetic_report.store, store)
    assert open_group(store, "analysis")["mw_map"].shape[-1] == 50
    write_analysis(analyse_store(store, map_nx=8))
    ds = open_group(store, "analysis").load()
    assert ds["mw_map"].shape[0] == len(POINTS) and ds["mw_map"].shape[-1] == 8
    assert float(ds["peak_stress"]) == pytest.approx(SIGMA_P, rel=1e-12)
    assert [x for x in validate_store(store, strict=False) if x.startswith("analysis")] == []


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
