"""A small real run (engine + run store) whose catalog must make physical sense (slow)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from mcsflow.cli import app

STUDY = Path(__file__).resolve().parents[2] / "workflows" / "typical_conditions.toml"


@pytest.mark.slow
def test_small_real_run_catalog(tmp_path: Path) -> None:
    store = tmp_path / "real.zarr"
    runner = CliRunner()
    r = runner.invoke(app, ["run", str(STUDY), "--out", str(store), "--scale", "0.06", "--json"])
    assert r.exit_code == 0, r.output
    n_cracks = json.loads(r.stdout.strip().splitlines()[-1])["cracks"]
    assert n_cracks > 0
    r = runner.invoke(app, ["analyse", str(store), "--workers", "0", "--json"])
    assert r.exit_code == 0, r.output
    ev = xr.open_zarr(store, group="events", zarr_format=3, consolidated=False).load()
    assert int(ev.member_count.sum()) == n_cracks
    assert np.all(ev.n_cracks.values >= 1)
    assert np.all(np.isfinite(ev.mw.values))
    assert np.all(np.diff(ev.start_step.values) >= 0)
    assert np.all(ev.peak_step.values <= ev.end_step.values)
    # 2-D moments of bond breaks in a cemented sand: Mw well inside the AE range
    assert float(ev.mw.min()) > -10.0 and float(ev.mw.max()) < -4.0
    from mcsflow.io import validate_store

    assert validate_store(store, strict=False) == []
