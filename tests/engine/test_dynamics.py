"""Energy and momentum of an undamped bonded lattice; a falling, spinning clump."""

from __future__ import annotations

import math

import numpy as np

from mcsflow.engine import DemState, Simulation
from mcsflow.materials import MaterialTable
from tests.engine.helpers import R, lattice


def test_undamped_bonded_lattice_conserves_energy_and_momentum(table: MaterialTable) -> None:
    """Drift of (kinetic + strain) energy < 1e-4 over 1e4 steps; momentum conserved (1e-12).

    Discs sit 2 % apart so only bonds act (no linear contact, no friction); energy is averaged
    over 1000-step windows at the start and end (the leapfrog's half-step kinetic energy
    oscillates within a step).
    """
    rng = np.random.default_rng(42)
    x, y, r = lattice(6, 6, 2.04 * R)
    st = DemState.from_arrays(x, y, r, material=rng.integers(0, 2, x.shape[0]))
    st.vx[:] = rng.normal(0.0, 0.01, x.shape[0])
    st.vy[:] = rng.normal(0.0, 0.01, x.shape[0])
    st.omega[:] = rng.normal(0.0, 5.0, x.shape[0])
    st.vx -= np.sum(st.mass * st.vx) / np.sum(st.mass)
    st.vy -= np.sum(st.mass * st.vy) / np.sum(st.mass)
    sim = Simulation(st, table, damping=0.0)
    i, j = sim.candidate_pairs(gap=0.1 * R)
    sim.install_bonds(i, j, np.full(i.shape[0], 0.8), np.full(i.shape[0], 1e30), 1e30)
    sim.dt = 0.2 * sim.critical_timestep()
    p0 = np.array([np.sum(st.mass * st.vx), np.sum(st.mass * st.vy)])
    scale = float(np.sum(st.mass * np.hypot(st.vx, st.vy)))
    energies = []
    for _ in range(1000):
        sim.run(10)
        energies.append(sim.kinetic_energy(synchronous=True) + sim.strain_energy())
    e = np.array(energies)
    e_start, e_end = e[:100].mean(), e[-100:].mean()
    assert abs(e_end - e_start) / e_start < 1e-4
    p1 = np.array([np.sum(st.mass * st.vx), np.sum(st.mass * st.vy)])
    assert np.all(np.abs(p1 - p0) < 1e-12 * scale)
    assert sim.contact_counts(walls=False).sum() == 2 * i.shape[0]  # bonds only, all intact


def test_clump_falls_and_spins_as_one_rigid_body(table: MaterialTable) -> None:
    """Free fall y(t) = y0 − g t²/2 (within g Δt t), spin θ = ω t, members keep their shape."""
    g = 9.81
    x = np.array([0.0, 1.5 * R, 0.0, 5.0 * R])
    y = np.array([0.0, 0.0, 1.5 * R, 0.0])
    st = DemState.from_arrays(x, y, [R, R, R, R], clump=[0, 0, 0, -1])
    assert st.n_clumps == 1
    st.clump_omega[0] = 30.0
    st.clump_vx[0] = 0.2
    sim = Simulation(st, table, damping=0.0, gravity=(0.0, -g))
    x0, y0 = st.clump_x[0], st.clump_y[0]
    d01 = math.hypot(st.x[1] - st.x[0], st.y[1] - st.y[0])
    sim.run(3000)
    t = sim.time
    assert math.isclose(st.clump_x[0], x0 + 0.2 * t, rel_tol=1e-12)
    assert abs(st.clump_y[0] - (y0 - 0.5 * g * t * t)) <= g * sim.dt * t
    assert math.isclose(st.clump_theta[0], 30.0 * t, rel_tol=1e-9)
    assert math.isclose(math.hypot(st.x[1] - st.x[0], st.y[1] - st.y[0]), d01, rel_tol=1e-12)
    # overlapping members never interact: no contact force on them
    assert np.all(sim._disc_f["fx"][:3] == 0.0)
    assert np.all(st.theta[:3] == st.clump_theta[0])
    # member velocity = V + ω × r
    rx, ry = st.x[1] - st.clump_x[0], st.y[1] - st.clump_y[0]
    assert math.isclose(st.vx[1], st.clump_vx[0] - st.clump_omega[0] * ry, rel_tol=1e-12)
    assert math.isclose(st.vy[1], st.clump_vy[0] + st.clump_omega[0] * rx, rel_tol=1e-12)
