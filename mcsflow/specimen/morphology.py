"""Crystal morphology metrics (paper Table 1 style) for polygons and for a plain baseline.

Per outline polygon (vertices in order, either orientation):
- equivalent radius  R_eq = sqrt(A / π)                                  [m]
- aspect ratio       sqrt(λ_max / λ_min) of the central second moment of area
                     (axis ratio of the ellipse with the same inertia)   [1], >= 1
- circularity        4 π A / P²                                          [1], 1 for a circle
- convexity          P_hull / P (ISO 9276-6 convexity)                   [1], 1 if convex
A is the shoelace area, P the perimeter, P_hull the perimeter of the convex hull.

The baseline is the "plain" crystal of the older approach: the initial body itself (circle of
radius R, or its equal-area ellipse) as a clump outline, sampled as a 64-gon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mcsflow.specimen.crystals import Polygons

FloatArray = npt.NDArray[np.float64]

METRICS: tuple[str, ...] = ("eq_radius", "aspect_ratio", "circularity", "convexity")


@dataclass(frozen=True, slots=True)
class Morphology:
    """Metrics per polygon, each an array of shape (n,) (see module docstring for units)."""

    eq_radius: FloatArray
    aspect_ratio: FloatArray
    circularity: FloatArray
    convexity: FloatArray

    def summary(self) -> dict[str, dict[str, float]]:
        """Mean, std, min and max of each metric."""
        out: dict[str, dict[str, float]] = {}
        for name in METRICS:
            v = getattr(self, name)
            out[name] = {
                "mean": float(np.mean(v)) if v.size else math.nan,
                "std": float(np.std(v)) if v.size else math.nan,
                "min": float(np.min(v)) if v.size else math.nan,
                "max": float(np.max(v)) if v.size else math.nan,
            }
        return out


def _hull_perimeter(x: FloatArray, y: FloatArray) -> float:
    """Perimeter of the convex hull of points (Andrew's monotone chain)."""
    pts = sorted(zip(x.tolist(), y.tolist(), strict=True))
    if len(pts) < 3:
        return 0.0

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = lower[:-1] + upper[:-1]
    h = np.asarray(hull)
    d = np.diff(np.vstack([h, h[:1]]), axis=0)
    return float(np.sum(np.hypot(d[:, 0], d[:, 1])))


def polygon_metrics(vx: FloatArray, vy: FloatArray, count: npt.ArrayLike) -> Morphology:
    """Metrics of ``n`` polygons given padded vertices ``vx, vy`` (n, v) [m] and ``count`` (n,)."""
    vx = np.atleast_2d(np.asarray(vx, dtype=np.float64))
    vy = np.atleast_2d(np.asarray(vy, dtype=np.float64))
    cnt = np.asarray(count, dtype=np.int64).reshape(-1)
    n, v = vx.shape
    k = np.arange(v)[None, :]
    valid = k < cnt[:, None]
    nxt = np.where(k + 1 < cnt[:, None], k + 1, 0)
    rows = np.arange(n)[:, None]
    x0, y0 = vx, vy
    x1, y1 = vx[rows, nxt], vy[rows, nxt]
    cr = np.where(valid, x0 * y1 - x1 * y0, 0.0)
    a = 0.5 * cr.sum(axis=1)
    sgn = np.where(a < 0, -1.0, 1.0)
    a_abs = np.abs(a)
    cx = (np.where(valid, (x0 + x1) * cr, 0.0).sum(axis=1)) / (6.0 * a)
    cy = (np.where(valid, (y0 + y1) * cr, 0.0).sum(axis=1)) / (6.0 * a)
    # second moments about the origin, then shift to the centroid
    ixx = sgn * np.where(valid, (y0 * y0 + y0 * y1 + y1 * y1) * cr, 0.0).sum(axis=1) / 12.0
    iyy = sgn * np.where(valid, (x0 * x0 + x0 * x1 + x1 * x1) * cr, 0.0).sum(axis=1) / 12.0
    ixy = (
        sgn
        * np.where(valid, (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0) * cr, 0.0).sum(axis=1)
        / 24.0
    )
    ixx_c = ixx - a_abs * cy * cy
    iyy_c = iyy - a_abs * cx * cx
    ixy_c = ixy - a_abs * cx * cy
    mean = 0.5 * (ixx_c + iyy_c)
    rad = np.sqrt((0.5 * (ixx_c - iyy_c)) ** 2 + ixy_c**2)
    lam_max, lam_min = mean + rad, np.maximum(mean - rad, 1e-300)
    per = np.where(valid, np.hypot(x1 - x0, y1 - y0), 0.0).sum(axis=1)
    hull = np.array([_hull_perimeter(vx[i, : cnt[i]], vy[i, : cnt[i]]) for i in range(n)])
    return Morphology(
        eq_radius=np.sqrt(a_abs / np.pi),
        aspect_ratio=np.sqrt(lam_max / lam_min),
        circularity=4.0 * np.pi * a_abs / per**2,
        convexity=hull / per,
    )


def crystal_morphology(polys: Polygons) -> Morphology:
    """Metrics of the crystals' polygons (eqs 7-13 outlines)."""
    return polygon_metrics(polys.vx, polys.vy, polys.count)


def baseline_outlines(polys: Polygons, n_vertices: int = 64) -> tuple[FloatArray, FloatArray]:
    """Outlines of the plain baseline: each crystal's initial body (circle of radius R, or the
    equal-area ellipse of axis ratio q, rotated by φ), as ``n_vertices``-gons; shapes (n, v)."""
    t = np.linspace(0.0, 2.0 * np.pi, n_vertices, endpoint=False)[None, :]
    sq = np.sqrt(polys.axis_ratio)[:, None]
    r = polys.body_radius[:, None]
    lx, ly = r * sq * np.cos(t), r / sq * np.sin(t)
    c, s = np.cos(polys.rotation)[:, None], np.sin(polys.rotation)[:, None]
    return polys.xc[:, None] + lx * c - ly * s, polys.yc[:, None] + lx * s + ly * c


def baseline_morphology(polys: Polygons, n_vertices: int = 64) -> Morphology:
    """Metrics of the plain baseline (circular / elliptic clumps of the same initial bodies)."""
    bx, by = baseline_outlines(polys, n_vertices)
    return polygon_metrics(bx, by, np.full(len(polys), n_vertices))
