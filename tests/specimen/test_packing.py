"""Genesis stages 1-3 on the engine: growth, servo, stress, floaters on small analytic cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.materials import load_table
from mcsflow.specimen.packing import GenesisPacker, PackingParams, floater_growth

E_WALL = 1.5e9  # Table 2 wall E* [Pa]: disc-wall k_n = 2 E*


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
                       2710.0, w, h, load_table(), params, threads=1)  # fmt: skip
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


def test_floater_growth_reaches_the_kth_neighbour() -> None:
    # disc 0 with neighbours at gaps 1, 3, 5 µm (radius 100 µm): to touch its 3rd-nearest it
    # grows 5 µm (+ 1e-6 r); with a 2 % limit it may not grow; with 4 neighbours needed neither
    r = np.full(4, 1e-4)
    i, j = np.array([0, 0, 0]), np.array([1, 2, 3])
    gap = np.array([3e-6, 1e-6, 5e-6])
    cand = np.array([0])
    assert floater_growth(cand, i, j, gap, r, 3, 0.1)[0] == pytest.approx(5e-6 + 1e-10)
    assert floater_growth(cand, i, j, gap, r, 3, 0.02)[0] == 0.0
    assert floater_growth(cand, i, j, gap, r, 4, 0.1)[0] == 0.0
    # disc 3 sees disc 0 from the j side only: its nearest neighbour is 5 µm away
    assert floater_growth(np.array([3]), i, j, gap, r, 1, 0.1)[0] == pytest.approx(5e-6 + 1e-10)


def test_wall_contacts_are_counted() -> None:
    # a disc pressed against the left wall and touching one disc: two contacts; the other disc
    # touches it only
    rr = 1e-4
    x, y = np.array([rr - 1e-7, 3 * rr - 2e-7]), np.full(2, 1e-3)
    none = np.zeros(0)
    pk = GenesisPacker(x, y, np.full(2, rr), 2650.0, none, none, 1e-5, np.zeros(0, np.int64),
                       2710.0, 2e-3, 2e-3, load_table(), PackingParams(), threads=1)  # fmt: skip
    pk.measures()
    assert pk.ncont.tolist() == [2, 1]


def _wall_virial(pk: GenesisPacker) -> float:
    """Σ f · lever of the disc-wall contacts [N m] (lever: centre to wall)."""
    w, kw, total = pk.walls, 2.0 * E_WALL, 0.0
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
    cw, ch = (w[1] - w[0]) / 2, (w[3] - w[2]) / 3
    fd, ep, cnt = pk.sim.cell_stress(w[0], w[2], cw, ch, 2, 3)
    tot = pk.sim.cell_stress(w[0] - 1.0, w[2] - 1.0, w[1] - w[0] + 2.0, w[3] - w[2] + 2.0, 1, 1)
    assert fd.sum() == pytest.approx(tot[0][0, 0], rel=1e-12)
    assert ep.sum() == pytest.approx(tot[1][0, 0], rel=1e-12) and cnt.sum() == tot[2][0, 0] > 0
    assert np.all(cnt > 0)
    b, _ = pk.sim.balance()
    assert cnt.sum() == b["disc_contacts"]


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
    r_new = pk.r.copy()
    r_new[left] *= 1.0 + 3.0 * first["mean_overlap"]
    pk.set_radii(r_new)

    def halves() -> tuple[float, float]:
        cw, ch = 0.5 * (w0[1] - w0[0]), w0[3] - w0[2]
        fd, _, _ = pk.sim.cell_stress(w0[0], w0[2], cw, ch, 2, 1)
        return float(fd[0, 0]) / (2.0 * cw * ch), float(fd[0, 1]) / (2.0 * cw * ch)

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
