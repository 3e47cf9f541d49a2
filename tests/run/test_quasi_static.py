"""Quasi-static check (issue 5, item 7): halving the platen speed moves σ_p, E₅₀ (secant at 50 %
of the peak, :mod:`mcsflow.loading.response`) and ε_p by less than 3 % at the default speed, on
the small specimen run to its post-peak stop. Slow: the half-speed run takes twice the steps."""

from __future__ import annotations

from pathlib import Path

import pytest

from mcsflow.io import open_group
from mcsflow.loading.response import macro_response
from tests.run.conftest import run_cli, study_variant

TOLERANCE = 0.03


@pytest.mark.slow
def test_halving_the_platen_speed_changes_little(tmp_path: Path, specimen_store: Path) -> None:
    got = {}
    for speed in (0.05, 0.025):
        cfg = study_variant(
            tmp_path, f"v{speed}", loading={"platen_speed": speed, "strain_limit": 0.02}
        )
        out = tmp_path / f"v{speed}.zarr"
        proc = run_cli("run", cfg, "--out", out, "--specimen", specimen_store, "--json")
        assert proc.returncode == 0, proc.stderr
        h = open_group(out, "history").load()
        got[speed] = macro_response(h["strain"].values, h["stress"].values)
    a, b = got[0.05], got[0.025]
    changes = {
        "peak_stress": abs(b.peak_stress - a.peak_stress) / a.peak_stress,
        "e50": abs(b.e50 - a.e50) / a.e50,
        "peak_strain": abs(b.peak_strain - a.peak_strain) / a.peak_strain,
    }
    print(f"default speed: {a}; half speed: {b}; relative changes: {changes}")
    assert all(v < TOLERANCE for v in changes.values()), changes
