"""Quasi-static check (issue 5, item 7): halving the platen speed moves σ_p, E₅₀ (secant at 50 %
of the peak, :mod:`mcsflow.loading.response`) and ε_p by less than 3 % at the default speed, on
scale-0.2 specimens (10 mm × 20 mm, ~8,000 discs), each run to its post-peak stop.

The criterion is applied to the mean response of three specimens (seeds): a single specimen this
small carries realisation noise of a few percent in its peak (one crack cascade more or less;
docs/run.md, "Quasi-static check"). Measured (0.05 → 0.025 m/s): seed 20260101 σ_p −0.13 %,
E₅₀ +0.96 %, ε_p −2.07 %; seed 2 −4.94 %, +0.42 %, −8.33 %; seed 3 −0.87 %, +0.31 %, +4.53 %;
mean response −2.0 %, +0.56 %, −2.2 %. Slow: six runs of ~47,000 or ~90,000 steps on 2 threads
(22.6 min measured; 15 min on a quiet machine)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mcsflow.io import open_group
from mcsflow.loading.response import macro_response
from tests.run.conftest import run_cli, study_variant

TOLERANCE = 0.03
SEEDS = (20260101, 2, 3)
SPEEDS = (0.05, 0.025)  # the default platen speed and half of it [m/s]
KEYS = ("peak_stress", "e50", "peak_strain")


def _response(tmp_path: Path, seed: int) -> dict[float, dict[str, float]]:
    """σ_p, E₅₀, ε_p of one seed's scale-0.2 specimen at both speeds."""
    geometry = {"scale": 0.2}
    engine = {"threads": 2}
    study = {"seed": seed}
    gen = study_variant(tmp_path, f"gen{seed}", geometry=geometry, engine=engine, study=study)
    spec = tmp_path / f"specimen{seed}.zarr"
    proc = run_cli("generate", gen, "--out", spec)
    assert proc.returncode == 0, proc.stderr
    got = {}
    for speed in SPEEDS:
        cfg = study_variant(
            tmp_path,
            f"s{seed}v{speed}",
            geometry=geometry,
            engine=engine,
            study=study,
            loading={"platen_speed": speed, "strain_limit": 0.02},
        )
        out = tmp_path / f"s{seed}v{speed}.zarr"
        proc = run_cli("run", cfg, "--out", out, "--specimen", spec, "--json", timeout=1200)
        assert proc.returncode == 0, proc.stderr
        h = open_group(out, "history").load()
        r = macro_response(h["strain"].values, h["stress"].values)
        assert r.peak_stress > 1e6  # a real peak, not the platen start
        got[speed] = {k: float(getattr(r, k)) for k in KEYS}
    return got


@pytest.mark.slow
@pytest.mark.timeout(2400)  # 15-23 min on 2 cores, over the suite's 900-s default
def test_halving_the_platen_speed_changes_little(tmp_path: Path) -> None:
    runs = [_response(tmp_path, seed) for seed in SEEDS]
    mean = {v: {k: np.mean([r[v][k] for r in runs]) for k in KEYS} for v in SPEEDS}
    full, half = mean[SPEEDS[0]], mean[SPEEDS[1]]
    changes = {k: abs(half[k] - full[k]) / full[k] for k in KEYS}
    each = [{k: (r[SPEEDS[1]][k] - r[SPEEDS[0]][k]) / r[SPEEDS[0]][k] for k in KEYS} for r in runs]
    print(f"per seed {dict(zip(SEEDS, each, strict=True))}; mean response changes {changes}")
    assert all(v < TOLERANCE for v in changes.values()), changes
