"""Genesis figures are written (Fig 2 stages, Fig 3 PSD)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mcsflow.specimen.crystals import CrystalParams
from mcsflow.specimen.figures import plot_crystal_stages, plot_psd
from mcsflow.specimen.psd import load_psd, sample_radii


def test_figures_written(tmp_path: Path) -> None:
    t = load_psd()
    r = sample_radii(t, 2e-5, np.random.default_rng(0))
    a = plot_psd(t.size, t.passing, r, tmp_path / "psd.png")
    b = plot_crystal_stages(CrystalParams(7.5e-5, 5e-4, 0.25, 8, 2), 3.75e-5, tmp_path / "c.png")
    for p in (a, b):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
