"""Morphology metrics (Table 1 style) on shapes with known values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.specimen.crystals import CrystalParams, draw_polygons
from mcsflow.specimen.morphology import (
    baseline_morphology,
    crystal_morphology,
    polygon_metrics,
)


def test_square_and_rectangle() -> None:
    vx = np.array([[0.0, 1.0, 1.0, 0.0], [0.0, 2.0, 2.0, 0.0]])
    vy = np.array([[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0]])
    m = polygon_metrics(vx, vy, [4, 4])
    assert m.eq_radius == pytest.approx([math.sqrt(1 / math.pi), math.sqrt(2 / math.pi)])
    # second moments of a b x h rectangle: b h^3/12 and h b^3/12 -> axis ratio b/h
    assert m.aspect_ratio == pytest.approx([1.0, 2.0])
    assert m.circularity == pytest.approx([4 * math.pi / 16, 4 * math.pi * 2 / 36])
    assert m.convexity == pytest.approx([1.0, 1.0])


def test_orientation_and_rotation_invariance() -> None:
    t = 0.7
    x = np.array([0.0, 3.0, 3.0, 0.0])
    y = np.array([0.0, 0.0, 1.0, 1.0])
    xr, yr = x * math.cos(t) - y * math.sin(t) + 5, x * math.sin(t) + y * math.cos(t) - 2
    m = polygon_metrics(np.vstack([xr, xr[::-1]]), np.vstack([yr, yr[::-1]]), [4, 4])
    assert m.aspect_ratio == pytest.approx([3.0, 3.0])
    assert m.eq_radius == pytest.approx([math.sqrt(3 / math.pi)] * 2)


def test_non_convex_star_and_circle() -> None:
    k = np.arange(10)
    rr = np.where(k % 2 == 0, 1.0, 0.4)
    sx, sy = rr * np.cos(k * np.pi / 5), rr * np.sin(k * np.pi / 5)
    m = polygon_metrics(sx[None], sy[None], [10])
    # hull = the regular pentagon of the outer points: perimeter 5 * 2 sin(36 deg)
    per = np.sum(np.hypot(np.diff(np.r_[sx, sx[0]]), np.diff(np.r_[sy, sy[0]])))
    assert m.convexity[0] == pytest.approx(10 * math.sin(math.pi / 5) / per)
    assert m.convexity[0] < 0.9
    t = np.linspace(0, 2 * np.pi, 256, endpoint=False)
    c = polygon_metrics(np.cos(t)[None], np.sin(t)[None], [256])
    assert c.circularity[0] == pytest.approx(1.0, abs=1e-3)
    assert c.aspect_ratio[0] == pytest.approx(1.0, abs=1e-9)


def test_irregular_crystals_differ_from_baseline() -> None:
    p = CrystalParams(7.5e-5, 5e-4, 0.25, 8, 2, axis_ratio=(1.0, 2.0))
    pol = draw_polygons(400, p, 0.01, 0.01, np.random.default_rng(3))
    irr, base = crystal_morphology(pol), baseline_morphology(pol)
    # baseline: circle/ellipse bodies -> convex; aspect ratio equals the drawn axis ratio
    assert np.allclose(base.convexity, 1.0)
    assert base.aspect_ratio == pytest.approx(pol.axis_ratio, rel=1e-3)
    # irregular polygons are less circular and (some) non-convex
    assert irr.circularity.mean() < base.circularity.mean()
    assert irr.convexity.min() < 1.0
    s = irr.summary()
    assert set(s) == {"eq_radius", "aspect_ratio", "circularity", "convexity"}
