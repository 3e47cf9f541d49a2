"""Mw cloud maps (Fig 7): interpolation known answers and the per-point event selection."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from mcsflow.analysis import cloud_maps, interpolate_mw
from mcsflow.analysis.cloud_maps import grid_axes
from mcsflow.analysis.points import MonitoringPoint

EXTENT = (0.0, 0.005, 0.0, 0.01)


def test_grid_axes_cell_centres() -> None:
    gx, gy = grid_axes(EXTENT, 5)
    assert gx.size == 5 and gy.size == 10  # square cells
    assert gx[0] == pytest.approx(0.0005) and gy[-1] == pytest.approx(0.0095)


def test_linear_field_reproduced_inside_hull(rng: np.random.Generator) -> None:
    """Linear interpolation is exact for a linear Mw field (to rounding) inside the hull."""
    x = np.r_[0.0, 0.005, 0.0, 0.005, rng.uniform(0, 0.005, 40)]
    y = np.r_[0.0, 0.0, 0.01, 0.01, rng.uniform(0, 0.01, 40)]
    mw = -7.0 + 100.0 * x - 30.0 * y
    gx, gy = grid_axes(EXTENT, 20)
    grid, how = interpolate_mw(x, y, mw, gx, gy)
    assert how == "linear"
    gxx, gyy = np.meshgrid(gx, gy)
    assert np.isfinite(grid).all()  # the corners span the extent
    np.testing.assert_allclose(grid, -7.0 + 100.0 * gxx - 30.0 * gyy, atol=1e-9)


def test_few_events_fall_back_to_nearest() -> None:
    gx, gy = grid_axes(EXTENT, 4)
    grid, how = interpolate_mw(
        np.array([0.001, 0.004]), np.array([0.005, 0.005]), np.array([-7.0, -6.0]), gx, gy
    )
    assert how == "nearest"
    assert set(np.unique(grid)) == {-7.0, -6.0}
    assert (grid[:, gx < 0.0025] == -7.0).all()


def test_collinear_events_fall_back_to_nearest() -> None:
    gx, gy = grid_axes(EXTENT, 4)
    x = np.array([0.001, 0.002, 0.003, 0.004])
    grid, how = interpolate_mw(x, x, np.array([-7.0, -6.8, -6.6, -6.4]), gx, gy)
    assert how == "nearest" and np.isfinite(grid).all()


def test_max_binning() -> None:
    gx, gy = grid_axes(EXTENT, 5)
    grid, how = interpolate_mw(
        np.array([0.0002, 0.0003, 0.0045]),
        np.array([0.0002, 0.0004, 0.0095]),
        np.array([-7.0, -6.5, -6.9]),
        gx,
        gy,
        method="max",
    )
    assert how == "max"
    assert grid[0, 0] == -6.5 and grid[-1, -1] == -6.9
    assert np.isnan(grid).sum() == grid.size - 2


def test_no_events_all_nan() -> None:
    gx, gy = grid_axes(EXTENT, 4)
    grid, how = interpolate_mw(np.zeros(0), np.zeros(0), np.zeros(0), gx, gy)
    assert how == "none" and np.isnan(grid).all()


def test_events_selected_by_point_step(rng: np.random.Generator) -> None:
    n = 30
    ev = xr.Dataset(
        {
            "start_step": ("event", np.arange(n, dtype=np.int64) * 10),
            "x": ("event", rng.uniform(0, 0.005, n)),
            "y": ("event", rng.uniform(0, 0.01, n)),
            "mw": ("event", np.r_[rng.normal(-6.7, 0.2, n - 1), np.nan]),
        }
    )
    pts = [
        MonitoringPoint("A", 1e-3, 0, 1e-3, 1e6, True),  # one event at step 0
        MonitoringPoint("B", 2e-3, 95, 2e-3, 2e6, True),  # steps 0..90: 10 events
        MonitoringPoint("C", 3e-3, 10_000, 3e-3, 3e6, True),  # all finite: 29
        MonitoringPoint("D", 4e-3, -1, np.nan, np.nan, False),  # not reached
    ]
    maps = cloud_maps(ev, pts, EXTENT, nx=10)
    assert maps["map_events"].values.tolist() == [1, 10, 29, 0]
    assert maps["mw_map"].shape == (4, 20, 10)
    assert maps.attrs["points"] == "A B C D"
    assert maps.attrs["map_method"].split(",") == ["nearest", "linear", "linear", "none"]
    assert np.isnan(maps["mw_map"].values[3]).all()
    finite = maps["mw_map"].values[2][np.isfinite(maps["mw_map"].values[2])]
    assert finite.min() >= np.nanmin(ev["mw"].values) - 1e-12
    assert finite.max() <= np.nanmax(ev["mw"].values) + 1e-12
