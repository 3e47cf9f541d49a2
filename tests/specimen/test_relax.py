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


def test_pair_stress_of_one_contact() -> None:
    r1, r2, ov = 1e-4, 2e-4, 1e-7
    x, y = np.array([0.0, r1 + r2 - ov]), np.zeros(2)
    r, mat = np.array([r1, r2]), np.array([0, 1])
    ptr, idx = relax.neighbour_list(x, y, r, np.full(2, -1), 0.1 * r1, -1, -1, 1, 1)
    k = 2 * min(r1, r2) * E[1] / (r1 + r2)
    fd, eps, n = relax.pair_stress(x, y, r, mat, E, ptr, idx, np.array([-1.0, 1.0, -1.0, 1.0]))
    assert fd == pytest.approx(k * ov * (r1 + r2 - ov), rel=1e-9)  # f · branch length
    assert eps == pytest.approx(ov / (r1 + r2), rel=1e-9) and n == 1
    # the pair belongs to the window holding its midpoint only
    mid = 0.5 * (r1 + r2 - ov)
    assert relax.pair_stress(x, y, r, mat, E, ptr, idx, np.array([mid + 1e-9, 1, -1, 1]))[2] == 0


def _wall_virial(pk: GenesisPacker) -> float:
    """Σ f · lever of the disc-wall contacts [N m] (lever: centre to wall)."""
    w, kw, total = pk.walls, 2.0 * pk.e_wall, 0.0
    for ov in (w[0] - (pk.x - pk.r), pk.x + pk.r - w[1], w[2] - (pk.y - pk.r), pk.y + pk.r - w[3]):
        c = ov > 0
        total += float(np.sum(kw * ov[c] * (pk.r[c] - ov[c])))
    return total


def test_contact_pressure_balances_the_walls_at_rest() -> None:
    # Love-Weber: at rest, Σ f·l over all contacts (pairs + walls) / 2A = mean wall stress
    pk, r = _small_packer(0, PackingParams(growth_steps=1000), 0.88)
    pk.grow(r)
    pk.cycle_until(20000, stress=False)
    m = pk.measures()
    assert m["ke_ratio"] < 1e-4 and m["unbalanced_ratio"] < 1e-2
    w = pk.walls
    area = (w[1] - w[0]) * (w[3] - w[2])
    p_pairs, _ = pk.contact_pressure()
    p_all = p_pairs + _wall_virial(pk) / (2.0 * area)
    assert p_all == pytest.approx(0.5 * (m["stress_x"] + m["stress_y"]), rel=0.02)
    assert p_pairs < p_all  # the pair measure alone misses the wall contacts


def test_cell_stress_sums_to_the_box() -> None:
    pk, r = _small_packer(2, PackingParams(growth_steps=500), 0.88)
    pk.grow(r)
    w = pk.walls
    fd, ep, cnt = np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2))
    cw, ch = (w[1] - w[0]) / 2, (w[3] - w[2]) / 3
    relax.cell_stress(pk.x, pk.y, pk.r, pk.mat, pk.emod, pk.ptr, pk.idx, w[0], w[2], cw, ch,
                      fd, ep, cnt)  # fmt: skip
    box = np.array([w[0] - 1.0, w[1] + 1.0, w[2] - 1.0, w[3] + 1.0])
    tot = relax.pair_stress(pk.x, pk.y, pk.r, pk.mat, pk.emod, pk.ptr, pk.idx, box)
    assert fd.sum() == pytest.approx(tot[0], rel=1e-12)
    assert ep.sum() == pytest.approx(tot[1], rel=1e-12) and cnt.sum() == tot[2] > 0
    assert np.all(cnt > 0)


def test_install_stress_relieves_a_local_excess() -> None:
    # after a first install (from ~45 MPa after growth), the left half's discs are grown: the
    # local radius servo brings both halves back to σ0 with the walls fixed
    s0 = 5e5
    p = PackingParams(growth_steps=1000, isotropic_stress=s0, radius_servo_cell=4.0)
    pk, r = _small_packer(3, p, 0.88)
    pk.grow(r)
    first = pk.install_stress(20000)
    assert first["contact_pressure"] == pytest.approx(s0, rel=0.2)
    w0 = pk.walls.copy()
    left = pk.x < 0.5 * (w0[0] + w0[1])
    pk.r[left] *= 1.0 + 3.0 * first["mean_overlap"]
    pk.rebuild()

    def halves() -> tuple[float, float]:
        xm = 0.5 * (w0[0] + w0[1])
        out = []
        for win in (np.array([w0[0], xm, w0[2], w0[3]]), np.array([xm, w0[1], w0[2], w0[3]])):
            fd, _, _ = relax.pair_stress(pk.x, pk.y, pk.r, pk.mat, pk.emod, pk.ptr, pk.idx, win)
            out.append(fd / (2.0 * (win[1] - win[0]) * (win[3] - win[2])))
        return out[0], out[1]

    hl, hr = halves()
    assert hl > 2.5 * s0 and hr == pytest.approx(s0, rel=0.4)  # a local excess
    m = pk.install_stress(20000)
    assert m["steps"] < 20000 and m["updates"] > 0
    assert m["contact_pressure"] == pytest.approx(s0, rel=0.2)
    hl, hr = halves()
    assert hl == pytest.approx(s0, rel=0.4) and hr == pytest.approx(s0, rel=0.4)
    assert np.array_equal(pk.walls, w0)  # walls fixed


def test_grid_helpers() -> None:
    from mcsflow.specimen.packing import _bilinear, _smooth

    a = np.full((3, 4), 2.5)
    assert np.allclose(_smooth(a), 2.5)
    # a linear field is reproduced exactly between the cell centres
    cx, cy = np.meshgrid(np.arange(4) + 0.5, np.arange(3) + 0.5)
    g = 2.0 * cx - 3.0 * cy
    x, y = np.array([0.7, 2.2, 3.4]), np.array([0.6, 1.9, 2.4])
    assert np.allclose(_bilinear(g, x, y, 0.0, 0.0, 1.0, 1.0), 2.0 * x - 3.0 * y)


@pytest.mark.parametrize("radius_servo", [True, False])
def test_pack_stages_with_either_stress_installer(radius_servo: bool) -> None:
    from mcsflow.specimen.packing import pack

    s0 = 5e5
    p = PackingParams(
        growth_steps=1000, settle_steps=1000, max_steps=12000, isotropic_stress=s0,
        radius_servo=radius_servo, radius_servo_cell=4.0,
    )  # fmt: skip
    pk, r = _small_packer(5, p, 0.86)
    w0 = pk.walls.copy()
    res = pack(pk, r)
    hand = res.stats["handoff"]
    assert len(res.stats["floater_rounds"]) >= 1
    if radius_servo:
        # walls never move; the stress is installed inside the box, after each floater round too
        assert np.array_equal(res.walls, w0)
        rounds = res.stats["radius_servo"]
        assert len(rounds) == 1 + sum(f["grown"] > 0 for f in res.stats["floater_rounds"])
        assert hand["contact_pressure"] == pytest.approx(s0, rel=0.5)
        # the servo shrank the radii from the grown state; floaters regrew by < 10 % a round
        assert np.median(res.radius / r) < 1.0
        assert np.all(res.radius <= (1.0 + p.floater_max_growth) ** p.floater_rounds * r)
    else:
        assert "radius_servo" not in res.stats
        assert not np.array_equal(res.walls, w0)  # the wall servo moved them
    for k in ("stress_x", "stress_y"):
        assert hand[k] == pytest.approx(s0, rel=0.5)
