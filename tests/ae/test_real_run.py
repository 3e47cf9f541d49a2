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
    # Mw is NaN exactly where the tensor vanished (M0 = 0: docs/ae.md, a tensor at or below
    # 1e-12 of its summed terms; forces between two source bodies cancel in eq 17)
    no_mw = ~np.isfinite(ev.mw.values)
    assert np.all(ev.m0.values[no_mw] == 0.0)
    assert np.all(ev.m0.values[~no_mw] > 0.0)
    assert np.all(np.diff(ev.start_step.values) >= 0)
    assert np.all(ev.peak_step.values <= ev.end_step.values)
    # The seed spread of the small study past its peak (tests/run/test_cli_run.py: the same
    # typical conditions at this scale, five specimens, store layout 3): mean Mw -6.84, sd
    # 0.076 between specimens; the smallest event -7.50 (sd 0.086), the largest -6.04
    # (sd 0.056). Mean ± 3 sd, and every finite Mw inside (smallest - 3 sd, largest + 3 sd):
    mw = ev.mw.values[np.isfinite(ev.mw.values)]
    assert mw.size >= 0.9 * ev.sizes["event"]
    assert abs(float(np.mean(mw)) - (-6.84)) <= 3 * 0.076, float(np.mean(mw))
    assert float(mw.min()) > -7.50 - 3 * 0.086 and float(mw.max()) < -6.04 + 3 * 0.056
    from mcsflow.io import validate_store

    assert validate_store(store, strict=False) == []
