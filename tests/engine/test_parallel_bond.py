"""Parallel bond: tension, shear and bending of a bonded pair (analytic checks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.engine import BOND_INTACT, BOND_SHEAR, BOND_TENSION, DemState, Simulation
from mcsflow.engine.kernels.contact_pbond import pbond_mode
from mcsflow.materials import MaterialTable

R = 1.0e-3
LAM = 0.5
RBAR = LAM * R
AREA = 2.0 * RBAR
INERT = 2.0 / 3.0 * RBAR**3


def _pair(table: MaterialTable, ten: float, coh: float, phi: float = 0.0) -> Simulation:
    """Two equal sand discs touching along x, bonded (λ̄ = 0.5), no damping."""
    st = DemState.from_arrays([0.0, 2.0 * R], [0.0, 0.0], [R, R])
    sim = Simulation(st, table, damping=0.0, taps=True, window_max=5)
    sim.install_bonds([0], [1], [LAM], [ten], [coh], phi=phi)
    sim.dt = 0.1 * sim.critical_timestep()
    return sim


def test_tension_stiffness_no_linear_tension_and_break(table: MaterialTable) -> None:
    """F̄_n = k̄_n Ā Δd (rel. 1e-9), linear part carries nothing in tension, break at pb_ten Ā."""
    ten = 5.0e6
    sim = _pair(table, ten, 1e30)
    st = sim.state
    knbar = table[0].emod / (2.0 * R)
    v = 3.0  # fast enough to reach pb_ten within the first quarter oscillation
    st.vx[:] = [-v, v]
    last_fn = 0.0
    broke_at = None
    for _ in range(20000):
        sim.run(1)
        if st.bond_state[0] != BOND_INTACT:
            broke_at = sim.step
            break
        gap = st.x[1] - st.x[0] - 2.0 * R
        assert math.isclose(st.bond_fn[0], knbar * AREA * gap, rel_tol=1e-9, abs_tol=1e-9)
        c = sim.contacts()
        # total force on i equals the bond force alone (no tension in the linear part): the
        # stretched bond pulls i (left) toward j, +F̄_n along x
        assert math.isclose(c["fx"][0], st.bond_fn[0], rel_tol=1e-12)
        last_fn = st.bond_fn[0]
    assert broke_at is not None
    assert st.bond_state[0] == BOND_TENSION
    cr = sim.drain_cracks(final=True)
    assert cr["mode"].tolist() == [1]
    incr = knbar * AREA * 2.0 * v * sim.dt * 1.01  # one step of loading
    assert ten * AREA <= cr["fn"][0] <= ten * AREA + incr
    assert last_fn < ten * AREA
    # after the break: force, moment removed; discs move apart freely
    assert st.bond_fn[0] == 0.0 and st.bond_m[0] == 0.0
    assert cr["step"][0] == broke_at


def test_shear_break_phi0(table: MaterialTable) -> None:
    """Pure shear (φ̄ = 0): break in mode 2 once |F̄_s|/Ā reaches pb_coh (within one step)."""
    coh = 4.0e6
    sim = _pair(table, 1e30, coh)
    st = sim.state
    v = 3.0
    st.vy[:] = [-v, v]
    for _ in range(40000):
        sim.run(1)
        if st.bond_state[0] != BOND_INTACT:
            break
        assert abs(st.bond_fs[0]) / AREA < coh
    assert st.bond_state[0] == BOND_SHEAR
    cr = sim.drain_cracks(final=True)
    assert cr["mode"].tolist() == [2]
    ksbar = table[0].emod / (2.0 * R) / table[0].kratio
    incr = ksbar * AREA * 2.0 * v * sim.dt * 1.5
    assert coh * AREA <= abs(cr["fs"][0]) <= coh * AREA + incr


@pytest.mark.parametrize(
    ("sig_n", "tau", "phi", "expected"),
    [
        (0.0, 0.99, 0.0, 0),  # below cohesion
        (0.0, 1.0, 0.0, 2),  # at cohesion: breaks
        (-1.0, 1.3, 30.0, 0),  # compression raises the strength: 1 + tan30 = 1.577
        (-1.0, 1.6, 30.0, 2),
        (0.5, 0.8, 30.0, 2),  # tension lowers it: 1 - 0.5 tan30 = 0.711
        (0.5, 0.7, 30.0, 0),
    ],
)
def test_capped_mohr_coulomb(sig_n: float, tau: float, phi: float, expected: int) -> None:
    """τ̄_c = pb_coh − min(σ, pb_ten) tan φ̄ (σ = F̄_n/Ā, tension +), tension checked first;
    pb_coh = 1, pb_ten = 2 and the expected modes worked out by hand in the table."""
    coh = 1.0
    ten = 2.0
    tanphi = math.tan(math.radians(phi))
    assert pbond_mode(sig_n * AREA, tau * AREA, 0.0, RBAR, ten, coh, tanphi, 1.0) == expected
    assert pbond_mode(sig_n * AREA, -tau * AREA, 0.0, RBAR, ten, coh, tanphi, 1.0) == expected
    # tension first: σ̄ ≥ pb_ten is mode 1 even when shear also exceeds
    assert pbond_mode(ten * AREA, 10 * coh * AREA, 0.0, RBAR, ten, coh, 0.0, 1.0) == 1
    # cap: with σ above pb_ten the strength would be pb_coh − pb_ten tan φ̄ (never reached:
    # tension breaks first); with a moment-free section σ̄ = σ
    assert pbond_mode(0.99 * ten * AREA, 0.0, 0.0, RBAR, ten, coh, 0.5, 1.0) == 0


def test_bending_stiffness_and_break(table: MaterialTable) -> None:
    """M̄ = −k̄_n Ī Δθ (rel. 1e-9) and a mode-1 break when β̄ |M̄| R̄ / Ī reaches pb_ten."""
    ten = 3.0e6
    sim = _pair(table, ten, 1e30)
    st = sim.state
    knbar = table[0].emod / (2.0 * R)
    w = 2000.0
    st.omega[:] = [-w, w]
    for _ in range(40000):
        sim.run(1)
        if st.bond_state[0] != BOND_INTACT:
            break
        dth = st.theta[1] - st.theta[0]
        assert math.isclose(st.bond_m[0], -knbar * INERT * dth, rel_tol=1e-9)
        # the moment dominates: no normal or shear loading of a symmetric rotation
        assert abs(st.bond_fn[0]) < 1e-6 * abs(st.bond_m[0]) / RBAR + 1e-12
    cr = sim.drain_cracks(final=True)
    assert cr["mode"].tolist() == [1]
    sigma = abs(cr["moment"][0]) * RBAR / INERT + cr["fn"][0] / AREA
    step_incr = knbar * INERT * 2.0 * w * sim.dt * RBAR / INERT * 1.5
    assert ten <= sigma <= ten + step_incr
    assert np.all(np.isfinite(st.omega))


def test_failure_table_holds_each_bonds_tanphi_and_beta(table: MaterialTable) -> None:
    """The kernels read tan φ̄ and β̄ from a table of the distinct pairs by a code per bond:
    every bond gets exactly its own values, and an in-place edit of the state is seen."""
    st = DemState.from_arrays([0.0, 2.0 * R, 4.0 * R, 6.0 * R], [0.0] * 4, [R] * 4)
    sim = Simulation(st, table, damping=0.0)
    phi = np.array([30.0, 15.0, 30.0])
    beta = np.array([1.0, 0.5, 1.0])
    sim.install_bonds([0, 1, 2], [1, 2, 3], [LAM] * 3, [1e30] * 3, [1e30] * 3, phi=phi, beta=beta)
    code, tanphi, b = sim._failure_sets()
    assert code.dtype == np.uint8 and tanphi.size == 2
    assert np.array_equal(tanphi[code], np.tan(np.radians(phi)))
    assert np.array_equal(b[code], beta)
    st.bond_beta[1] = 0.25
    st.bond_phi[2] = 20.0
    code, tanphi, b = sim._failure_sets()
    assert tanphi.size == 3
    assert np.array_equal(b[code], [1.0, 0.25, 1.0])
    assert np.array_equal(tanphi[code], np.tan(np.radians([30.0, 15.0, 20.0])))
