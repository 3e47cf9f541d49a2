"""Linear contact law: two-disc impact and disc on a wall (analytic cases)."""

from __future__ import annotations

import math

import numpy as np

from mcsflow.engine import DemState, Simulation
from mcsflow.materials import MaterialTable

R = 1.0e-3
RHO = 2650.0


def test_two_disc_normal_impact(table: MaterialTable) -> None:
    """Restitution 1 (no damping) and contact duration π √(m*/k_n) within 1.5 %."""
    v0 = 0.1
    st = DemState.from_arrays([0.0, 2.0 * R + 2e-6], [0.0, 0.0], [R, R], density=RHO)
    st.vx[:] = [v0, -v0]
    sim = Simulation(st, table, damping=0.0, safety=0.02)
    m = RHO * math.pi * R * R
    kn = 2.0 * R * table[0].emod / (2.0 * R)
    t_c = math.pi * math.sqrt(0.5 * m / kn)
    in_contact = 0
    for _ in range(int(3.0 * t_c / sim.dt) + 200):
        sim.run(1)
        if st.x[1] - st.x[0] < 2.0 * R:
            in_contact += 1
    assert st.vx[0] < 0.0 < st.vx[1]
    assert abs(st.vx[1] - v0) / v0 < 1e-3
    assert abs(st.vx[0] + v0) / v0 < 1e-3
    assert abs(in_contact * sim.dt - t_c) / t_c < 0.015
    # no friction or spin in a head-on impact
    assert np.all(st.omega == 0.0)


def test_contacts_report_the_force_on_body_i(table: MaterialTable) -> None:
    """contacts(): a compressed pair pushes i away from j (force on i along x_i − x_j), magnitude
    k_n · overlap (rel. 1e-9), contact point midway; a disc-wall row gives the force on the disc."""
    overlap = 1.0e-6
    ang = 0.3  # j up and to the right of i
    d = 2.0 * R - overlap
    x = [0.0, d * math.cos(ang), 10.0 * R]
    y = [5.0 * R, 5.0 * R + d * math.sin(ang), R - overlap]
    st = DemState.from_arrays(x, y, [R, R, R], density=RHO)
    st.add_wall(5 * R, 0.0, 15 * R, 0.0)
    sim = Simulation(st, table, damping=0.0)
    c = sim.contacts()
    assert c["i"].tolist() == [0, 2] and c["j"].tolist() == [1, -1]
    kn = 2.0 * R * table[0].emod / (2.0 * R)
    f_i = np.array([c["fx"][0], c["fy"][0]])
    from_j_to_i = np.array([x[0] - x[1], y[0] - y[1]]) / d
    assert np.isclose(np.linalg.norm(f_i), kn * overlap, rtol=1e-9)
    assert np.allclose(f_i / np.linalg.norm(f_i), from_j_to_i, rtol=0.0, atol=1e-12)
    # the engine's own resultant on disc i is this contact force (nothing else touches it)
    fx_i, fy_i = sim._disc_f["fx"][0], sim._disc_f["fy"][0]
    assert np.isclose(fx_i, f_i[0], rtol=1e-12) and np.isclose(fy_i, f_i[1], rtol=1e-12)
    assert np.isclose(c["cx"][0], 0.5 * (x[0] + x[1]), rtol=1e-12)
    # wall below disc 2 pushes it up: force on the disc (i), kept as before
    assert np.isclose(c["fy"][1], 2.0 * table["wall"].emod * overlap, rtol=1e-9)
    assert c["fx"][1] == 0.0


def test_disc_on_wall_static_force(table: MaterialTable) -> None:
    """Force on the wall = k_n · overlap with k_n = 2 t E* (disc-wall deformability)."""
    overlap = 1.0e-6
    st = DemState.from_arrays([0.0], [R - overlap], [R], density=RHO)
    st.add_wall(-5 * R, 0.0, 5 * R, 0.0)
    sim = Simulation(st, table, damping=0.0)
    kn = 2.0 * table["wall"].emod
    f = sim.wall_forces()
    assert np.isclose(f[0, 1], -kn * overlap, rtol=1e-9)
    assert f[0, 0] == 0.0
    assert np.isclose(sim.wall_stress()[0], kn * overlap / (10 * R), rtol=1e-9)


def test_disc_settles_on_wall_under_gravity(table: MaterialTable) -> None:
    """With damping α = 0.7 the disc comes to rest at overlap m g / k_n (rel. 1e-4)."""
    g = 9.81
    st = DemState.from_arrays([0.0], [R], [R], density=RHO)
    st.add_wall(-5 * R, 0.0, 5 * R, 0.0)
    sim = Simulation(st, table, damping=0.7, gravity=(0.0, -g))
    sim.run(4000)
    kn = 2.0 * table["wall"].emod
    expected = st.mass[0] * g / kn
    assert abs((R - st.y[0]) - expected) / expected < 1e-4
    assert abs(st.vy[0]) < 1e-9


def test_local_damping_single_oscillator(table: MaterialTable) -> None:
    """Local damping: successive peak amplitudes shrink by √((1 − α)/(1 + α)) (within 1 %).

    A disc bounces on a wall under gravity without leaving it: a linear oscillator about
    y_eq. Per half cycle the energy falls by (1 − α)/(1 + α), i.e. Q = π / (2α) for small α.
    """
    g = 9.81
    alpha = 0.05
    st = DemState.from_arrays([0.0], [R], [R], density=RHO)
    st.add_wall(-5 * R, 0.0, 5 * R, 0.0)
    sim = Simulation(st, table, damping=alpha, gravity=(0.0, -g), safety=0.05)
    kn = 2.0 * table["wall"].emod
    y_eq = R - st.mass[0] * g / kn
    st.y[0] = y_eq - 0.5 * st.mass[0] * g / kn  # start displaced, half the static overlap
    ys = []
    period = 2 * math.pi * math.sqrt(st.mass[0] / kn)
    for _ in range(int(4 * period / sim.dt)):
        sim.run(1)
        ys.append(st.y[0] - y_eq)
    u = np.array(ys)
    # extrema: sign changes of the discrete derivative
    du = np.diff(u)
    idx = np.flatnonzero(np.sign(du[1:]) != np.sign(du[:-1])) + 1
    amps = np.abs(u[idx])
    ratio = amps[1:] / amps[:-1]
    expected = math.sqrt((1 - alpha) / (1 + alpha))
    assert amps.size >= 6
    assert np.all(np.abs(ratio - expected) < 0.01)
