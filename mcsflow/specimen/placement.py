"""Initial placement: non-overlapping sand discs at reduced radii around the crystals.

Random sequential addition (RSA) in the box, largest discs first: a disc of reduced radius
f·r is tried at uniform random positions until it overlaps no placed disc, no calcite seed and no
wall. Overlap tests use a linked-list cell grid (cell size = the largest reduced diameter), so a
try costs O(1) and the whole placement is linear in the number of discs.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from mcsflow.errors import RunError

FloatArray = npt.NDArray[np.float64]


@njit(cache=True)
def _cell_of(x: float, y: float, cell: float, ncx: int, ncy: int) -> int:
    cx = min(max(int(x / cell), 0), ncx - 1)
    cy = min(max(int(y / cell), 0), ncy - 1)
    return cy * ncx + cx


@njit(cache=True)
def rsa_kernel(
    fixed_x: FloatArray,
    fixed_y: FloatArray,
    fixed_r: FloatArray,
    radii: FloatArray,
    width: float,
    height: float,
    cell: float,
    u: FloatArray,
    max_tries: int,
    out_x: FloatArray,
    out_y: FloatArray,
) -> int:
    """Place discs of ``radii`` (in order) among fixed discs; returns the number placed.

    ``u`` is a buffer of U(0,1) numbers consumed in pairs (wraps around; its length must exceed
    2·max_tries). Stops at the first disc that does not fit in ``max_tries`` tries.
    """
    ncx = max(1, int(width / cell))
    ncy = max(1, int(height / cell))
    cell_x = width / ncx
    cell_y = height / ncy
    cell = max(cell_x, cell_y)
    nf = fixed_x.size
    n = radii.size
    head = np.full(ncx * ncy, -1, np.int64)
    nxt = np.full(nf + n, -1, np.int64)
    px = np.empty(nf + n)
    py = np.empty(nf + n)
    pr = np.empty(nf + n)
    for k in range(nf):
        px[k], py[k], pr[k] = fixed_x[k], fixed_y[k], fixed_r[k]
        cx = min(max(int(px[k] / cell_x), 0), ncx - 1)
        cy = min(max(int(py[k] / cell_y), 0), ncy - 1)
        c = cy * ncx + cx
        nxt[k] = head[c]
        head[c] = k
    pos = 0
    nu = u.size
    for d in range(n):
        r = radii[d]
        ok = False
        for _ in range(max_tries):
            x = r + (width - 2.0 * r) * u[pos % nu]
            y = r + (height - 2.0 * r) * u[(pos + 1) % nu]
            pos += 2
            cx = min(max(int(x / cell_x), 0), ncx - 1)
            cy = min(max(int(y / cell_y), 0), ncy - 1)
            clear = True
            for gy in range(max(cy - 1, 0), min(cy + 2, ncy)):
                for gx in range(max(cx - 1, 0), min(cx + 2, ncx)):
                    k = head[gy * ncx + gx]
                    while k >= 0:
                        dx = x - px[k]
                        dy = y - py[k]
                        s = r + pr[k]
                        if dx * dx + dy * dy < s * s:
                            clear = False
                            break
                        k = nxt[k]
                    if not clear:
                        break
                if not clear:
                    break
            if clear:
                ok = True
                break
        if not ok:
            return d
        k = nf + d
        px[k], py[k], pr[k] = x, y, r
        c = cy * ncx + cx
        nxt[k] = head[c]
        head[c] = k
        out_x[d] = x
        out_y[d] = y
    return n


def place_discs(
    radii: FloatArray,
    fixed_x: FloatArray,
    fixed_y: FloatArray,
    fixed_r: FloatArray,
    width: float,
    height: float,
    rng: np.random.Generator,
    *,
    max_tries: int = 20_000,
) -> tuple[FloatArray, FloatArray]:
    """Non-overlapping centres [m] for discs of ``radii`` [m] (already reduced), shape (n,) each.

    Fixed discs (the calcite seeds) are obstacles. Raises :class:`RunError` naming how many
    discs fitted if the box is too full (lower ``packing.initial_radius_factor``).
    """
    n = radii.size
    out_x = np.empty(n)
    out_y = np.empty(n)
    r_big = float(max(radii.max() if n else 0.0, fixed_r.max() if fixed_r.size else 0.0))
    cell = max(2.0 * r_big, 1e-12)
    cell = min(cell, width, height)
    u = rng.random(max(8 * n, 4 * max_tries + 8))
    placed = rsa_kernel(
        fixed_x, fixed_y, fixed_r, radii, width, height, cell, u, max_tries, out_x, out_y
    )
    if placed < n:
        raise RunError(
            f"packing: composition cannot be packed: only {placed} of {n} sand discs fit at the "
            "initial reduced radii (lower packing.initial_radius_factor)"
        )
    return out_x, out_y


def reduced_fraction(radii: FloatArray, fixed_r: FloatArray, width: float, height: float) -> float:
    """Solid area fraction [1] of discs ``radii`` plus fixed discs in the box."""
    return float((np.sum(radii**2) + np.sum(fixed_r**2)) * math.pi / (width * height))
