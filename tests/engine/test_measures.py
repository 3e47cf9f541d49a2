"""The compiled measures (``engine/kernels/measures.py``) against hand-derived values."""

from __future__ import annotations

import numpy as np
import pytest

from mcsflow.engine import DemState, Simulation
from mcsflow.materials import MaterialTable
from tests.engine.helpers import R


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
