"""Coulomb friction of the linear part (pfc-lpbm-and-ae.md §1): sliding at μF_n against a wall
and against a disc, the torque of the shear force, and the shear reset when surfaces separate.

Every case is undamped (α = 0) so the motion has a closed form; no case depends on a seed.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mcsflow.engine import DemState, Simulation
from mcsflow.materials import MaterialTable
from tests.engine.helpers import pair_frame

R = 1.0e-3
RHO = 2650.0
G = 9.81


def _with_wall_friction(table: MaterialTable, mu: float) -> MaterialTable:
    """Table 2 with a frictional wall class (the shipped wall is frictionless)."""
    rows = list(table.classes)
    rows[3] = replace(rows[3], friction=mu)
    return MaterialTable(tuple(rows))  # type: ignore[arg-type]


def test_disc_slides_on_a_frictional_wall_then_rolls(table: MaterialTable) -> None:
    """A disc resting on a floor (μ = 0.4) launched at v0 without spin: Coulomb sliding.

    While the contact point slips, the wall's shear force is capped at μF_n = μmg exactly, so
    each step changes v by −μgΔt and ω by −a μmg Δt / I (torque of the shear force about the
    centre, lever a = R − overlap/2, I = mR²/2). Slip stops when v + ωa = 0, at
    t* = v0 / (μg (1 + m a²/I)) = v0 / (3μg), and the disc rolls on at v* = v0 / (1 + I/(m a²))
    = 2v0/3 (angular momentum about the contact point is conserved).
    """
    mu = 0.4
    tab = _with_wall_friction(table, mu)
    kn = 2.0 * tab["wall"].emod
    st = DemState.from_arrays([0.0], [R], [R], density=RHO)
    m, inertia = float(st.mass[0]), float(st.inertia[0])
    ov = m * G / kn
    st.y[0] = R - ov  # static overlap: F_n = mg from the first step
    v0 = 0.02
    st.vx[0] = v0
    st.add_wall(-50 * R, 0.0, 50 * R, 0.0)
    sim = Simulation(st, tab, damping=0.0, gravity=(0.0, -G))
    dt = sim.dt
    a = R - 0.5 * ov
    t_star = v0 / (mu * G * (1.0 + m * a * a / inertia))
    n_star = t_star / dt
    sim.run(1)  # the first move uses the unloaded start; friction acts from the next one
    slip_steps = 0
    rolled_at = None
    for k in range(int(1.5 * n_star) + 10):
        v_before, w_before = float(st.vx[0]), float(st.omega[0])
        f = sim.wall_forces()[0]  # force on the wall = −force on the disc
        fn, fs = -float(f[1]), -float(f[0])
        sim.run(1)
        if rolled_at is not None:
            continue  # sticking now: the spring oscillates below the cap
        if v_before + w_before * a > 0.0 and st.vx[0] + st.omega[0] * a > 0.0:
            slip_steps += 1
            # F_n = mg to the resolution of the overlap (3e-11 m) at y ≈ R: ulp(R) / overlap
            assert fn == pytest.approx(m * G, rel=1e-6)
            assert abs(fs) == pytest.approx(mu * fn, rel=1e-12)  # the cap, exactly
            assert fs < 0.0  # against the motion
            assert st.vx[0] - v_before == pytest.approx(-mu * G * dt, rel=1e-9)
            # torque of the shear force about the centre: a F_s, clockwise for F_s < 0
            assert st.omega[0] - w_before == pytest.approx(a * fs * dt / inertia, rel=1e-9)
        else:
            rolled_at = k + 2
    assert slip_steps > 100
    assert rolled_at is not None and abs(rolled_at - n_star) <= 2.0
    tail = []
    for _ in range(200):
        sim.run(1)
        tail.append(float(st.vx[0]))
    # rolling: the stick spring oscillates (amplitude μmg) about zero force; the mean speed is
    # v* to far better than the 1e-3 asked here
    assert np.mean(tail) == pytest.approx(2.0 * v0 / 3.0, rel=1e-3)


def test_oblique_impact_in_gross_slip(table: MaterialTable) -> None:
    """Two equal discs collide with normal closing speed V_n and a tangential speed V_t large
    enough that the contact slips throughout (V_t > 6 μ V_n for equal discs).

    Every contact step carries |F_s| = μ F_n (sand-sand μ = 0.7), so the tangential impulse is
    μ times the normal one; restitution is 1 without damping, so the normal impulse is m V_n
    and each disc's tangential speed changes by μ V_n, its spin by μ m V_n a / I ≈ 2 μ V_n / R.
    Linear and angular momentum (orbital + spin, about the origin) are conserved.
    """
    mu = table[0].friction
    vn = 0.01
    vt = 7.0 * mu * vn  # slip at the end: V_t − 6μV_n = μV_n > 0
    st = DemState.from_arrays([0.0, 2.0 * R + 1e-7], [0.0, 0.0], [R, R], density=RHO)
    st.vx[:] = [0.5 * vn, -0.5 * vn]
    st.vy[:] = [-0.5 * vt, 0.5 * vt]
    sim = Simulation(st, table, damping=0.0, safety=0.05)
    m, inertia = float(st.mass[0]), float(st.inertia[0])

    def ang_mom() -> float:
        return float(np.sum(m * (st.x * st.vy - st.y * st.vx) + inertia * st.omega))

    l0, px0 = ang_mom(), float(np.sum(m * st.vx))
    jn = js = 0.0
    touched = 0
    for _ in range(40000):
        sim.run(1)
        c = sim.contacts()
        if c["i"].size:
            fn, fs = pair_frame(sim, 0)
            assert abs(fs) == pytest.approx(mu * fn, rel=1e-12)
            jn += fn * sim.dt
            js += fs * sim.dt
            touched += 1
        elif touched:
            break
    assert touched > 50
    assert abs(js) == pytest.approx(mu * jn, rel=1e-12)
    # the contact normal turns by ~V_t t_c / 2R ≈ 1e-3 rad while they slide: 0.3 % is its size
    assert jn == pytest.approx(m * vn, rel=3e-3)
    assert st.vy[1] - 0.5 * vt == pytest.approx(-mu * vn, rel=3e-3)
    assert st.vy[0] + 0.5 * vt == pytest.approx(mu * vn, rel=3e-3)
    assert st.omega[0] == pytest.approx(st.omega[1], rel=1e-9)
    assert abs(st.omega[0]) == pytest.approx(mu * m * vn * R / inertia, rel=3e-3)
    assert float(np.sum(m * st.vx)) == pytest.approx(px0, abs=1e-15)
    assert ang_mom() == pytest.approx(l0, rel=1e-9)


def test_shear_resets_when_surfaces_separate(table: MaterialTable) -> None:
    """A stuck disc-disc contact and a stuck disc-wall contact store a shear force; pulled apart
    for one step and put back, each starts again from zero shear (no memory of the old one)."""
    tab = _with_wall_friction(table, 0.5)
    ov = 2.0e-6
    st = DemState.from_arrays([0.0, 2.0 * R - ov, 10 * R], [0.0, 0.0, R - ov], [R, R, R])
    st.add_wall(5 * R, 0.0, 15 * R, 0.0)
    sim = Simulation(st, tab, damping=0.0, safety=0.1)
    ks_pair = table[0].emod / table[0].kratio
    ks_wall = 2.0 * tab["wall"].emod / tab["wall"].kratio
    # one step of tangential sliding below the cap loads the shear springs
    st.vy[1] = 1e-3
    st.vx[2] = 1e-3
    sim.run(1)
    _, fs_pair = pair_frame(sim, 0)
    fs_wall = float(sim.wall_forces()[0, 0])  # on the wall: +ks δ for a disc moving +x
    # one step of v_t Δt; the contact forces change the speeds within the step by ~1e-5
    assert abs(fs_pair) == pytest.approx(ks_pair * 1e-3 * sim.dt, rel=1e-4)
    assert fs_wall == pytest.approx(ks_wall * 1e-3 * sim.dt, rel=1e-4)
    assert abs(fs_pair) < table[0].friction * table[0].emod * ov  # stuck, below the cap
    saved = st.x.copy(), st.y.copy()
    st.vx[:] = st.vy[:] = st.omega[:] = 0.0
    st.x[1] += 2.0 * ov  # apart by ov, well inside the Verlet skin
    st.y[2] += 2.0 * ov
    sim.run(1)
    assert sim.contacts()["i"].size == 0
    st.x[:], st.y[:] = saved
    st.vx[:] = st.vy[:] = st.omega[:] = 0.0
    sim.run(1)
    _, fs_back = pair_frame(sim, 0)
    assert abs(fs_back) < 1e-6 * abs(fs_pair)
    assert abs(sim.wall_forces()[0, 0]) < 1e-6 * fs_wall
