"""Genesis DEM: contact law, wall loads, servo and relaxation on small analytic cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.specimen import relax
from mcsflow.specimen.packing import GenesisPacker, PackingParams

E = np.array([1.5e9, 0.85e9, 1.25e9])


def _forces(x: np.ndarray, y: np.ndarray, r: np.ndarray, mat: np.ndarray, walls: np.ndarray):
    n = x.size
    ptr, idx = relax.neighbour_list(x, y, r, np.full(n, -1), 0.1 * r.min(), -1, -1, 1, 1)
    fx, fy, nc = np.zeros(n), np.zeros(n), np.zeros(n, np.int64)
    relax.disc_forces(x, y, r, mat, E, ptr, idx, walls, 1.5e9, fx, fy, nc)
    return fx, fy, nc


def test_pair_force_deformability_method() -> None:
    r1, r2, ov = 1e-4, 2e-4, 1e-7
    x = np.array([0.0, r1 + r2 - ov])
    fx, fy, nc = _forces(x, np.zeros(2), np.array([r1, r2]), np.array([0, 1]),
                         np.array([-1.0, 1.0, -1.0, 1.0]))  # fmt: skip
    k = 2 * min(r1, r2) * E[1] / (r1 + r2)  # k_n = A E* / L, A = 2 min(R) t, L = R1 + R2
    assert fx[1] == pytest.approx(k * ov, rel=1e-9)
    assert fx[0] == pytest.approx(-k * ov, rel=1e-9)
    assert fy == pytest.approx([0.0, 0.0]) and nc.tolist() == [1, 1]


def test_wall_load_of_squeezed_disc() -> None:
    r, d = 1e-4, 2e-7
    walls = np.array([-r + d, r - d, -1.0, 1.0])
    out = np.zeros(8)
    relax.wall_loads(np.zeros(1), np.zeros(1), np.array([r]), np.array([0]), walls, 1.5e9, out)
    assert out[0] == pytest.approx(2 * 1.5e9 * d)  # k = 2 t E* (disc-wall)
    assert out[1] == pytest.approx(2 * 1.5e9 * d)
    assert out[4:6].tolist() == [1.0, 1.0]


def _small_packer(
    seed: int, params: PackingParams, solid: float
) -> tuple[GenesisPacker, np.ndarray]:
    from mcsflow.specimen.placement import place_discs

    rng = np.random.default_rng(seed)
    w = h = 2e-3
    r = rng.uniform(5e-5, 1e-4, 100)
    r *= math.sqrt(solid * w * h / (math.pi * np.sum(r**2)))
    r = np.sort(r)[::-1]
    none = np.zeros(0)
    x, y = place_discs(0.7 * r, none, none, none, w, h, rng)
    pk = GenesisPacker(x, y, 0.7 * r, 2650.0, none, none, 1e-5, np.zeros(0, np.int64),
                       2710.0, w, h, E, 1.5e9, params)  # fmt: skip
    return pk, r


def test_growth_then_relaxation_reaches_equilibrium() -> None:
    # solid fraction 0.88 is above 2-D jamming: a rigid, stressed packing must come to rest
    pk, r = _small_packer(0, PackingParams(growth_steps=1000), 0.88)
    pk.grow(r)
    assert pk.porosity() == pytest.approx(0.12, abs=1e-9)
    pk.cycle_until(20000, stress=False)
    m = pk.measures()
    assert m["ke_ratio"] < 1e-4 and m["unbalanced_ratio"] < 1e-2


def test_servo_installs_isotropic_stress() -> None:
    p = PackingParams(growth_steps=1000, isotropic_stress=5e5, stress_tolerance=0.05)
    pk, r = _small_packer(1, p, 0.84)
    pk.grow(r)
    pk.servo_on()
    pk.cycle_until(40000, stress=True)
    m = pk.measures()
    assert m["stress_x"] == pytest.approx(5e5, rel=0.05)
    assert m["stress_y"] == pytest.approx(5e5, rel=0.05)


def test_wall_contacts_are_counted() -> None:
    # a disc pressed against the left wall and touching one disc: two contacts
    r = 1e-4
    x = np.array([r - 1e-7, 3 * r - 2e-7])
    _, _, nc = _forces(x, np.zeros(2), np.array([r, r]), np.array([0, 0]),
                       np.array([0.0, 1.0, -1.0, 1.0]))  # fmt: skip
    assert nc.tolist() == [2, 1]
