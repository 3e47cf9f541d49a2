"""Every figure renders to a non-trivial PNG from analysis objects (no store, no pyplot)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mcsflow.analysis import (
    b_value,
    cloud_maps,
    fit_growth,
    force_segments,
    macro_parameters,
    mw_histogram,
)
from mcsflow.analysis.points import MonitoringPoint
from mcsflow.plotting import (
    plot_cloud_map,
    plot_crack_growth,
    plot_force_chains,
    plot_gutenberg_richter,
    plot_mw_histogram,
    plot_stress_strain,
    save,
)
from tests.analysis.synthetic_store import history_rows, lattice

PNG = b"\x89PNG\r\n\x1a\n"


def check_png(path: Path, min_bytes: int = 5000) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG and len(data) > min_bytes, (path, len(data))


@pytest.fixture
def history() -> xr.Dataset:
    return xr.Dataset({k: ("sample", v) for k, v in history_rows().items()})


def points() -> list[MonitoringPoint]:
    return [
        MonitoringPoint("A", 1e-3, 2000, 1e-3, 2.4e6, True),
        MonitoringPoint("B", 2e-3, 4000, 2e-3, 4.0e6, True),
        MonitoringPoint("F", 9e-3, -1, np.nan, np.nan, False),
    ]


def test_stress_strain_and_growth(history: xr.Dataset, tmp_path: Path) -> None:
    m = macro_parameters(history["strain"].values, history["stress"].values)
    check_png(save(plot_stress_strain(history, points(), m), tmp_path / "ss.png"))
    total = (history["cracks_tensile"] + history["cracks_shear"]).values
    fit = fit_growth(history["step"].values, total)
    check_png(save(plot_crack_growth(history["step"].values, total, fit), tmp_path / "g.png"))
    bad = fit_growth(history["step"].values[:3], total[:3])
    fig = plot_crack_growth(history["step"].values[:3], total[:3], bad)
    check_png(save(fig, tmp_path / "g_nofit.png"), 2000)


def test_magnitude_figures(rng: np.random.Generator, tmp_path: Path) -> None:
    mw = rng.normal(-6.7, 0.25, 500)
    check_png(save(plot_mw_histogram(mw_histogram(mw)), tmp_path / "h.png"))
    check_png(save(plot_gutenberg_richter(mw, b_value(mw)), tmp_path / "gr.png"))


def test_cloud_map_and_force_chains(rng: np.random.Generator, tmp_path: Path) -> None:
    n = 60
    ev = xr.Dataset(
        {
            "start_step": ("event", np.sort(rng.integers(0, 5000, n))),
            "x": ("event", rng.uniform(0, 0.005, n)),
            "y": ("event", rng.uniform(0, 0.01, n)),
            "mw": ("event", rng.normal(-6.7, 0.25, n)),
        }
    )
    maps = cloud_maps(ev, points(), (0.0, 0.005, 0.0, 0.01), nx=20)
    check_png(save(plot_cloud_map(maps, "B", events=ev), tmp_path / "c.png"))
    discs, contacts = lattice()
    ds = xr.Dataset({k: ("disc", v) for k, v in discs.items()})
    for k, v in contacts.items():
        ds[k] = ("contact", v)
    ds.attrs.update(point="B", strain=2e-3, stress=4e6)
    seg = force_segments(ds)
    fig = plot_force_chains(seg, fmax=4000.0, cracks_xy=np.array([[0.001, 0.002]]))
    check_png(save(fig, tmp_path / "f.png"))


def test_no_pyplot_state() -> None:
    """The plotting layer builds Figures directly: nothing registers with pyplot."""
    if "matplotlib.pyplot" in sys.modules:
        import matplotlib.pyplot as plt

        assert plt.get_fignums() == []
