"""The compiled measures (``engine/kernels/measures.py``) against hand-derived values."""

from __future__ import annotations

import numpy as np
import pytest

from mcsflow.engine import DemState, Simulation
from mcsflow.engine.kernels import layout as L
from mcsflow.materials import MaterialTable
from tests.engine.helpers import R, bonded_specimen


def test_strain_energy_of_an_overlapped_pair_and_a_pressed_wall(table: MaterialTable) -> None:
    """Two equal sand discs overlapping by δ: E = ½ k_n δ² with k_n = 2 E* R·R/(2R) = E*
    (t = 1 m, no shear); a third disc pressed into a wall by δ_w: ½ F_n²/k_w, k_w = 2 E*_wall,
    F_n = k_w δ_w. Bonds: none. Forces at the current positions (computed at the start)."""
    delta, delta_w = 1e-3 * R, 2e-3 * R
    x = np.array([0.0, 2.0 * R - delta, 10.0 * R])
    y = np.array([5.0 * R, 5.0 * R, R - delta_w])
    st = DemState.from_arrays(x, y, np.full(3, R))
    st.add_wall(5.0 * R, 0.0, 15.0 * R, 0.0)
    sim = Simulation(st, table, damping=0.0)
    e_pair = 0.5 * table[0].emod * delta**2
    k_w = 2.0 * table["wall"].emod
    e_wall = 0.5 * (k_w * delta_w) ** 2 / k_w
    assert sim.strain_energy() == pytest.approx(e_pair + e_wall, rel=1e-9)
    assert sim.contact_counts().tolist() == [1, 1, 1]
    assert sim.contact_counts(walls=False).tolist() == [1, 1, 0]


def test_bonded_touching_pair_counts_once_and_stores_bond_energy(table: MaterialTable) -> None:
    """A bonded pair that also overlaps is one contact per disc; its bond, stretched by nothing
    yet, holds no energy; the linear part holds ½ k_n δ²."""
    delta = 1e-3 * R
    st = DemState.from_arrays([0.0, 2.0 * R - delta], [0.0, 0.0], [R, R])
    sim = Simulation(st, table, damping=0.0)
    i, j = sim.candidate_pairs(gap=0.0)
    sim.install_bonds(i, j, 1.0, 1e30, 1e30)
    assert sim.contact_counts().tolist() == [1, 1]
    assert sim.strain_energy() == pytest.approx(0.5 * table[0].emod * delta**2, rel=1e-9)


def test_in_contact_marks_bonded_touching_and_wall_discs_only(table: MaterialTable) -> None:
    """A bonded pair with a gap, a touching pair, a disc pressed on a wall, an isolated disc and
    a listed pair that does not touch: only the first three kinds are in contact (the wall
    contact only with ``walls``), as ``contact_counts(...) > 0`` says."""
    x = np.array([0.0, 2.1 * R, 10.0 * R, 11.99 * R, 20.0 * R, 30.0 * R, 40.0 * R, 42.2 * R])
    y = np.full(8, 5.0 * R)
    y[4] = 0.99 * R  # disc 4 overlaps the wall y = 0
    st = DemState.from_arrays(x, y, np.full(8, R))
    st.add_wall(15.0 * R, 0.0, 25.0 * R, 0.0)
    sim = Simulation(st, table, damping=0.0)
    sim.install_bonds(np.array([0]), np.array([1]), 1.0, 1e30, 1e30)
    pairs = set(zip(*(a.tolist() for a in sim.candidate_pairs(gap=0.3 * R)), strict=True))
    assert (6, 7) in pairs  # listed, apart
    with_walls = [True, True, True, True, True, False, False, False]
    assert sim.in_contact(walls=True).tolist() == with_walls
    assert sim.in_contact(walls=False).tolist() == with_walls[:4] + [False] * 4
    for walls in (True, False):
        assert np.array_equal(sim.in_contact(walls=walls), sim.contact_counts(walls=walls) > 0)


def test_in_contact_and_strain_energy_on_a_cracking_specimen(table: MaterialTable) -> None:
    """On a bonded specimen that is breaking, the contact mask equals ``contact_counts > 0``,
    and the strain energy is the same float with 1 and 2 threads (its terms are summed in row
    order) and matches the sum of its terms from the contacts and bonds, evaluated in numpy."""
    sim = bonded_specimen(table, threads=2)
    sim.run(1500)
    nt, ns = sim.crack_counts()
    assert nt + ns > 0
    for walls in (True, False):
        assert np.array_equal(sim.in_contact(walls=walls), sim.contact_counts(walls=walls) > 0)
    e2 = sim.strain_energy()
    sim.threads = 1
    e1 = sim.strain_energy()
    assert np.float64(e1).tobytes() == np.float64(e2).tobytes()
    s = sim.state
    i, j, touch, ov = sim._touching_pairs()
    cls = s.material[i] + s.material[j]
    emod, kratio = table.column("emod")[cls], table.column("kratio")[cls]
    kn = 2.0 * np.minimum(s.radius[i], s.radius[j]) * emod / (s.radius[i] + s.radius[j])
    p = int(sim._iv[L.IV_PARITY])
    fs = sim._pairs["fs"][p][: i.shape[0]]
    e_pairs = np.sum(np.where(touch, 0.5 * (kn * ov * ov + fs * fs * kratio / kn), 0.0))
    nwc = int(sim._iv[L.IV_NWC])
    fx, fy, fsw = sim._wc["fx"][:nwc], sim._wc["fy"][:nwc], sim._wc["fs"][p][:nwc]
    knw = 2.0 * table.column("emod")[3]
    ksw = knw / table.column("kratio")[3]
    fn2 = np.maximum(fx * fx + fy * fy - fsw * fsw, 0.0)
    e_walls = np.sum(np.where((fx != 0) | (fy != 0), 0.5 * (fn2 / knw + fsw * fsw / ksw), 0.0))
    ok = s.bond_state == 3
    rb = s.bond_rbar[ok]
    h = sim._bond_h[ok]
    area, inert = 2.0 * rb, (2.0 / 3.0) * rb**3
    e_bonds = np.sum(
        0.5 * (h[:, 0] ** 2 / (s.bond_kn[ok] * area) + h[:, 1] ** 2 / (s.bond_ks[ok] * area)
               + h[:, 2] ** 2 / (s.bond_kn[ok] * inert))
    )  # fmt: skip
    assert e2 > 0.0
    assert e2 == pytest.approx(e_pairs + e_walls + e_bonds, rel=1e-12)
