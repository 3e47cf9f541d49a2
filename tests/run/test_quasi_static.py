"""Quasi-static check (issue 5, item 7): halving the platen speed moves σ_p, E₅₀ (secant at 50 %
of the peak, :mod:`mcsflow.loading.response`) and ε_p by less than 3 % at the default speed, on
the scale-0.2 specimen (10 mm × 20 mm, ~8,000 discs) of the study seed, run to its post-peak stop
(measured: −0.13 %, +0.96 %, −2.07 %).

Known limit (docs/run.md, "Quasi-static check"): the peak of a specimen this small carries
realisation noise of a few percent — for seed 2 the same halving moves σ_p by −4.9 % and ε_p by
−8.3 % — so this shows the criterion for the study's specimen, not for every one; at scale 0.1
(~2,000 discs) the study seed itself moves by 8 %. Slow: two runs of ~47,000 and ~90,000 steps on
2 threads (about 5 minutes)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mcsflow.io import open_group
from mcsflow.loading.response import macro_response
from tests.run.conftest import run_cli, study_variant

TOLERANCE = 0.03


@pytest.mark.slow
def test_halving_the_platen_speed_changes_little(tmp_path: Path) -> None:
    geometry = {"scale": 0.2}
    engine = {"threads": 2}
    gen = study_variant(tmp_path, "gen", geometry=geometry, engine=engine)
    spec = tmp_path / "specimen.zarr"
    proc = run_cli("generate", gen, "--out", spec)
    assert proc.returncode == 0, proc.stderr
    got = {}
    for speed in (0.05, 0.025):
        cfg = study_variant(
            tmp_path,
            f"v{speed}",
            geometry=geometry,
            engine=engine,
            loading={"platen_speed": speed, "strain_limit": 0.02},
        )
        out = tmp_path / f"v{speed}.zarr"
        proc = run_cli("run", cfg, "--out", out, "--specimen", spec, "--json", timeout=1200)
        assert proc.returncode == 0, proc.stderr
        h = open_group(out, "history").load()
        got[speed] = macro_response(h["strain"].values, h["stress"].values)
    a, b = got[0.05], got[0.025]
    assert a.peak_stress > 1e6  # both runs reached a real peak, not the platen start
    changes = {
        "peak_stress": abs(b.peak_stress - a.peak_stress) / a.peak_stress,
        "e50": abs(b.e50 - a.e50) / a.e50,
        "peak_strain": abs(b.peak_strain - a.peak_strain) / a.peak_strain,
    }
    print(f"default speed: {a}; half speed: {b}; relative changes: {changes}")
    assert all(v < TOLERANCE for v in changes.values()), changes
