"""Porosity of an inner measurement window, away from the vessel walls.

Discs pack looser against a flat wall (a boundary layer about one grain thick), so the
porosity of the whole box 1 − Σ π r² / A_box (PFC convention) depends on the box size: at
scale 0.1 the layer is ten times more of the area than at scale 1. Like PFC's measurement
circles, :func:`window_porosity` measures inside a window inset from the walls by ``margin``:
the window is rasterised on a square grid of pixel size ``pixel`` [m] and a pixel is solid when
its centre lies in any disc (union of discs: overlaps counted once; at the genesis stress they
are ~1e-4 of a radius, so this equals the PFC sum of areas to well below the tolerances).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

F64 = npt.NDArray[np.float64]


@njit(cache=True)
def _rasterise(x: F64, y: F64, r: F64, x0: float, y0: float, nx: int, ny: int, pixel: float) -> int:
    grid = np.zeros((ny, nx), np.bool_)
    for k in range(x.size):
        i0 = max(0, int(np.floor((x[k] - r[k] - x0) / pixel)))
        i1 = min(nx - 1, int(np.floor((x[k] + r[k] - x0) / pixel)))
        j0 = max(0, int(np.floor((y[k] - r[k] - y0) / pixel)))
        j1 = min(ny - 1, int(np.floor((y[k] + r[k] - y0) / pixel)))
        rr = r[k] * r[k]
        for j in range(j0, j1 + 1):
            py = y0 + (j + 0.5) * pixel - y[k]
            for i in range(i0, i1 + 1):
                px = x0 + (i + 0.5) * pixel - x[k]
                if px * px + py * py <= rr:
                    grid[j, i] = True
    return int(grid.sum())


def window_porosity(x: F64, y: F64, r: F64, walls: F64, margin: float, pixel: float) -> float:
    """Porosity [1] of the window [left + margin, right − margin] × [bottom + margin, top −
    margin] (``walls`` = left, right, bottom, top [m]); NaN if the window is empty."""
    x0, x1 = walls[0] + margin, walls[1] - margin
    y0, y1 = walls[2] + margin, walls[3] - margin
    if x1 <= x0 or y1 <= y0:
        return math.nan
    nx = max(1, round((x1 - x0) / pixel))
    ny = max(1, round((y1 - y0) / pixel))
    px = (x1 - x0) / nx
    py = (y1 - y0) / ny
    p = min(px, py)
    nx, ny = round((x1 - x0) / p), round((y1 - y0) / p)
    solid = _rasterise(
        np.ascontiguousarray(x), np.ascontiguousarray(y), np.ascontiguousarray(r),
        x0, y0, nx, ny, p,
    )  # fmt: skip
    return 1.0 - solid / float(nx * ny)
