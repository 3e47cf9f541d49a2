"""Irregular crystals (eqs 7-13) and near-linear seed assignment."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from mcsflow.errors import ConfigError
from mcsflow.specimen.crystals import (
    CrystalParams,
    SeedLattice,
    _inside,
    draw_polygons,
    generate_crystals,
)

P = CrystalParams(r_min=7.5e-5, r_max=5e-4, gamma=0.25, n_vertices=8, n_vertices_std=2)


def test_polygon_equations_bounds() -> None:
    rng = np.random.default_rng(0)
    pol = draw_polygons(2000, P, 0.01, 0.02, rng)
    # eq 7: R in [R_min, R_max]; eq 9: gamma R / 2 <= dR <= gamma R
    assert np.all((pol.body_radius >= P.r_min) & (pol.body_radius <= P.r_max))
    dr = pol.body_radius - pol.inner
    assert np.allclose(pol.outer - pol.body_radius, dr)
    assert np.all(dr >= 0.5 * P.gamma * pol.body_radius - 1e-15)
    assert np.all(dr <= P.gamma * pol.body_radius + 1e-15)
    # eq 10: vertex count in [N - N_std, N + N_std], all values used
    assert set(np.unique(pol.count)) == set(range(6, 11))
    # eqs 11-13 (circle body): every vertex radius from the centre in [R_in, R_out]
    rk = np.hypot(pol.vx - pol.xc[:, None], pol.vy - pol.yc[:, None])
    assert np.all(rk >= pol.inner[:, None] * (1 - 1e-12))
    assert np.all(rk <= pol.outer[:, None] * (1 + 1e-12))
    # equal central angles: consecutive vertex angles differ by 2 pi / N_v (before rotation)
    i = 5
    n = pol.count[i]
    ang = np.unwrap(np.arctan2(pol.vy[i, :n] - pol.yc[i], pol.vx[i, :n] - pol.xc[i]))
    assert np.allclose(np.diff(ang), 2 * np.pi / n)


def test_elliptic_body_stretches_polygons() -> None:
    p = CrystalParams(7.5e-5, 5e-4, 0.25, 8, 2, axis_ratio=(2.0, 2.0))
    pol = draw_polygons(500, p, 0.01, 0.02, np.random.default_rng(1))
    rk = np.hypot(pol.vx - pol.xc[:, None], pol.vy - pol.yc[:, None])
    # semi-axes R sqrt(2) and R / sqrt(2) bound the vertex radii
    assert np.all(rk <= pol.outer[:, None] * math.sqrt(2) * (1 + 1e-12))
    assert np.all(rk >= pol.inner[:, None] / math.sqrt(2) * (1 - 1e-12))
    assert rk.max() / pol.outer.max() > 1.2


def test_point_in_polygon_matches_matplotlib() -> None:
    rng = np.random.default_rng(2)
    pol = draw_polygons(20, P, 1e-3, 1e-3, rng)
    pts = rng.random((2000, 2)) * 1.6e-3 - 3e-4
    for k in range(len(pol)):
        n = pol.count[k]
        path = MplPath(np.column_stack([pol.vx[k, :n], pol.vy[k, :n]]))
        ref = path.contains_points(pts)
        got = np.array([_inside(x, y, pol.vx[k], pol.vy[k], n) for x, y in pts])
        # points exactly on an edge may differ; there are none at random
        assert np.array_equal(got, ref)


def test_seed_assignment_is_exact_and_disjoint() -> None:
    w, h, r = 0.006, 0.012, 3.75e-5
    cs = generate_crystals(P, r, 0.031, w, h, np.random.default_rng(4))
    lat = SeedLattice.for_box(r, w, h)
    allx, ally = lat.xy(np.arange(lat.size))
    pts = np.column_stack([allx, ally])
    owner = np.full(lat.size, -1)
    for k in range(cs.n_crystals):
        n = cs.polygons.count[k]
        path = MplPath(np.column_stack([cs.polygons.vx[k, :n], cs.polygons.vy[k, :n]]))
        inside = path.contains_points(pts)
        assert np.all(owner[inside] == -1), "two crystals share a seed"
        owner[inside] = k
    got = np.full(lat.size, -1)
    # map each assigned seed back to its lattice site by nearest centre
    idx = {(round(x / r, 6), round(y / r, 6)): s for s, (x, y) in enumerate(pts)}
    for x, y, c in zip(cs.seed_x, cs.seed_y, cs.seed_crystal, strict=True):
        got[idx[(round(x / r, 6), round(y / r, 6))]] = c
    assert np.array_equal(got, owner)
    # seeds inside the box, seed-area fraction on target
    assert np.all((cs.seed_x >= r - 1e-12) & (cs.seed_x <= w - r + 1e-12))
    frac = cs.seed_x.size * math.pi * r**2 / (w * h)
    assert abs(frac - 0.031) < 0.002


def test_scale_one_seed_count_near_paper() -> None:
    cs = generate_crystals(P, 3.75e-5, 0.031, 0.05, 0.10, np.random.default_rng(5))
    assert abs(cs.seed_x.size / 33_955 - 1) < 0.05
    assert abs(cs.seed_x.size - cs.target_seeds) <= max(3, 0.002 * cs.target_seeds)
    assert np.all(np.diff(cs.seed_crystal) >= 0)  # grouped by crystal


def test_bad_crystal_inputs() -> None:
    with pytest.raises(ConfigError, match="r_min"):
        CrystalParams(5e-4, 5e-4, 0.25, 8, 2)
    with pytest.raises(ConfigError, match="gamma"):
        CrystalParams(7.5e-5, 5e-4, 1.0, 8, 2)
    with pytest.raises(ConfigError, match="cannot be packed"):
        generate_crystals(P, 3.75e-5, 0.6, 0.004, 0.004, np.random.default_rng(0))
