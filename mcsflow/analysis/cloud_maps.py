"""Mw cloud maps (Fig 7): the moment magnitude of the events up to each monitoring point,
interpolated onto a regular grid over the specimen.

For a point with step s, the events with ``start_step <= s`` and a finite Mw are used (the
event's centre x, y; its Mw). ``method``:

- ``"linear"`` (default, the paper's "interpolation method"): ``scipy.interpolate.griddata``
  linear on the Delaunay triangulation of the event centres; NaN outside their convex hull.
  Falls back to ``"nearest"`` when there are fewer than 3 events or they are collinear.
- ``"nearest"``: nearest event everywhere in the extent.
- ``"max"``: the largest Mw of the events in each cell (binned; NaN in empty cells).

Grid: cell centres of ``nx`` columns over the extent's width and ``ny`` rows (default: cells
as square as the extent allows) over its height; coordinates in metres.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import xarray as xr
from scipy.interpolate import griddata
from scipy.spatial import QhullError
from scipy.stats import binned_statistic_2d

from mcsflow.analysis.points import MonitoringPoint

Method = Literal["linear", "nearest", "max"]
Extent = tuple[float, float, float, float]  # x0, x1, y0, y1 [m]


def specimen_extent(tree: xr.DataTree) -> Extent:
    """(x0, x1, y0, y1) [m] of the specimen: vessel walls, else disc bounds of a snapshot."""
    if "specimen" in tree.children:
        sp = tree["specimen"]
        names = ("wall_left", "wall_right", "wall_bottom", "wall_top")
        if all(n in sp for n in names):
            x0, x1, y0, y1 = (float(sp[n].values) for n in names)
            if x1 > x0 and y1 > y0:
                return x0, x1, y0, y1
    if "snapshots" in tree.children:
        for node in tree["snapshots"].children.values():
            if "x" in node and node["x"].size:
                x, y, r = (np.asarray(node[k].values) for k in ("x", "y", "r"))
                return (
                    float((x - r).min()),
                    float((x + r).max()),
                    float((y - r).min()),
                    float((y + r).max()),
                )
    raise ValueError("no specimen walls and no snapshot discs: cannot place the map")


def grid_axes(extent: Extent, nx: int, ny: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centre coordinates (gx (nx,), gy (ny,)) [m] over ``extent``."""
    x0, x1, y0, y1 = extent
    if ny is None:
        ny = max(1, round(nx * (y1 - y0) / (x1 - x0)))
    gx = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    gy = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    return gx, gy


def interpolate_mw(
    x: np.ndarray,
    y: np.ndarray,
    mw: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    *,
    method: Method = "linear",
) -> tuple[np.ndarray, str]:
    """Mw on the grid (shape (ny, nx)) from scattered events, and the method actually used."""
    x, y, mw = (np.asarray(v, dtype=np.float64) for v in (x, y, mw))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(mw)
    x, y, mw = x[ok], y[ok], mw[ok]
    out = np.full((gy.size, gx.size), np.nan)
    if x.size == 0:
        return out, "none"
    if method == "max":
        dx = (gx[1] - gx[0]) if gx.size > 1 else 1.0
        dy = (gy[1] - gy[0]) if gy.size > 1 else 1.0
        ex = np.append(gx - dx / 2, gx[-1] + dx / 2)
        ey = np.append(gy - dy / 2, gy[-1] + dy / 2)
        stat = binned_statistic_2d(y, x, mw, statistic="max", bins=[ey, ex]).statistic
        return np.asarray(stat, dtype=np.float64), "max"
    gxx, gyy = np.meshgrid(gx, gy)
    used: str = method
    if method == "linear":
        if x.size < 3:
            used = "nearest"
        else:
            try:
                return griddata((x, y), mw, (gxx, gyy), method="linear"), "linear"
            except QhullError:
                used = "nearest"
    return griddata((x, y), mw, (gxx, gyy), method="nearest"), used


def cloud_maps(
    events: xr.Dataset,
    points: list[MonitoringPoint],
    extent: Extent,
    *,
    nx: int = 50,
    ny: int | None = None,
    method: Method = "linear",
) -> xr.Dataset:
    """Mw maps at each monitoring point: dims (point, grid_y, grid_x).

    Variables: ``mw_map`` (NaN where undefined), ``map_events`` (events used per point);
    coordinates ``grid_x``, ``grid_y`` [m]; attrs ``points`` (names, space separated),
    ``map_method`` per point (comma separated), ``requested_method``.
    """
    gx, gy = grid_axes(extent, nx, ny)
    start = np.asarray(events["start_step"].values, dtype=np.int64)
    ex, ey, emw = (np.asarray(events[k].values, dtype=np.float64) for k in ("x", "y", "mw"))
    maps = np.full((len(points), gy.size, gx.size), np.nan)
    counts = np.zeros(len(points), dtype=np.int64)
    used: list[str] = []
    for k, p in enumerate(points):
        sel = (start <= p.step) & np.isfinite(emw) if p.reached else np.zeros_like(start, bool)
        counts[k] = int(sel.sum())
        maps[k], how = interpolate_mw(ex[sel], ey[sel], emw[sel], gx, gy, method=method)
        used.append(how)
    return xr.Dataset(
        {
            "mw_map": (("point", "grid_y", "grid_x"), maps),
            "map_events": (("point",), counts),
        },
        coords={"grid_x": ("grid_x", gx), "grid_y": ("grid_y", gy)},
        attrs={
            "points": " ".join(p.name for p in points),
            "map_method": ",".join(used),
            "requested_method": method,
        },
    )
