"""Quasi-static controls of the engine (genesis): friction override, scaled masses, radius growth
in the step loop, the wall stress servo, balance measures and per-cell stress; known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.engine import DemState, Simulation
from mcsflow.errors import RunError
from mcsflow.materials import MaterialTable

R = 1.0e-3
E_SS = 1.5e9  # Table 2 sand-sand E* [Pa] (k_n = E* for two equal discs)
E_W = 1.5e9  # wall E* [Pa] (k_n = 2 E*)


def _pair(table: MaterialTable, ov: float, **kw: object) -> Simulation:
    """Two equal sand discs on the x axis overlapping by ``ov`` [m]."""
    st = DemState.from_arrays([0.0, 2 * R - ov], [0.0, 0.0], [R, R], 2650.0, 0)
    return Simulation(st, table, damping=0.0, threads=1, taps=False, **kw)  # type: ignore[arg-type]


def test_friction_override_removes_the_shear_force(table: MaterialTable) -> None:
    # a compressed pair sliding tangentially: the table's μ = 0.7 gives a shear force, μ = 0 none
    out = {}
    for mu in (None, 0.0):
        sim = _pair(table, 1e-6)
        sim.set_friction(mu)
        sim.set_masses([1e9, 1e9])  # heavy: the pair stays compressed
        sim.state.vy[1] = 1e-3  # tangential sliding of disc 1
        sim.run(5)
        c = sim.contacts()
        st = sim.state
        dx, dy = st.x[1] - st.x[0], st.y[1] - st.y[0]
        fx, fy = float(c["fx"][0]), float(c["fy"][0])
        d = math.hypot(dx, dy)
        out[mu] = ((fx * dx + fy * dy) / d, (fx * dy - fy * dx) / d)  # normal, tangential [N]
    fn, ft = out[0.0]
    assert fn < 0.0 and abs(ft) <= 1e-12 * abs(fn)  # purely normal, pushing disc 0 away
    assert abs(out[None][1]) > 1e-3 * abs(out[None][0])  # the frictional contact has shear
    with pytest.raises(RunError, match="mu"):
        _pair(table, 0.0).set_friction(-0.1)


def test_set_masses_sets_the_inertia_of_the_motion(table: MaterialTable) -> None:
    # undamped first step from rest: v(Δt/2) = F Δt / m with the set mass, F = k_n ov
    ov = 1e-6
    sim = _pair(table, ov)
    m = np.array([2.0, 5.0])
    sim.set_masses(m)
    assert sim.state.inertia == pytest.approx(0.5 * m * R**2)
    sim.run(1)
    f = E_SS * ov
    assert sim.state.vx == pytest.approx([-f * sim.dt / 2.0, f * sim.dt / 5.0], rel=1e-6)
    with pytest.raises(RunError, match="positive"):
        sim.set_masses([1.0, 0.0])


def test_radius_growth_in_the_step_loop_closes_a_gap_beyond_the_skin(
    table: MaterialTable,
) -> None:
    # two heavy discs 0.5 mm apart, skin 0.1 mm: they are not neighbours at the start; growing
    # each by 0.5 mm over 100 steps must bring the pair into the list (rebuild on growth) and
    # give the spring force of the final overlap, k_n = E* (equal discs)
    gap, grow, steps = 5e-4, 5e-4, 100
    st = DemState.from_arrays([0.0, 2 * R + gap], [0.0, 0.0], [R, R], 2650.0, 0)
    sim = Simulation(st, table, damping=0.7, threads=1, taps=False, skin=1e-4)
    sim.set_masses([1e12, 1e12])  # they do not move
    m0 = st.mass.copy()
    sim.grow_radii(np.full(2, grow / steps), steps)
    sim.run(60)
    assert sim.growth_steps_left == steps - 60
    assert st.radius == pytest.approx(R + 60 * grow / steps, rel=1e-12)
    sim.run(60)  # growth stops after ``steps`` steps
    assert sim.growth_steps_left == 0
    assert st.radius == pytest.approx(R + grow, rel=1e-12)
    assert np.array_equal(st.mass, m0)  # masses unchanged by growth
    ov = 2 * (R + grow) - (2 * R + gap)
    c = sim.contacts()
    assert c["i"].tolist() == [0] and c["j"].tolist() == [1]
    assert -c["fx"][0] == pytest.approx(E_SS * ov, rel=1e-6)
    assert sim.n_rebuilds >= 2  # the start, and at least one rebuild on growth
    with pytest.raises(RunError, match="dr"):
        sim.grow_radii([-1e-6, 0.0], 10)


def _disc_between_walls(table: MaterialTable, gap: float) -> tuple[Simulation, int]:
    """A disc touching a fixed left wall; a right wall ``gap`` [m] from it (id returned)."""
    st = DemState.from_arrays([0.0], [0.0], [R], 2650.0, 0)
    st.add_wall(-R, -2 * R, -R, 2 * R)  # left, direction +y: discs to its right
    st.add_wall(R + gap, 2 * R, R + gap, -2 * R)  # right, direction −y
    sim = Simulation(st, table, damping=0.7, threads=1, taps=False, skin=0.2 * R)
    return sim, 1


def test_wall_servo_moves_at_v_max_until_contact(table: MaterialTable) -> None:
    # no contact: the servo asks for more than v_max inward, so the wall moves at exactly v_max
    sim, w = _disc_between_walls(table, 0.5 * R)
    vmax = 1e-3
    sim.servo_walls([w], 1e5, 0.5, vmax, lengths=[2 * R])
    x0 = sim.state.wall_x0[w]
    sim.run(20)
    # the servo sets the velocity after step 1's force pass: 19 steps at −v_max
    assert sim.state.wall_x0[w] - x0 == pytest.approx(-19 * vmax * sim.dt, rel=1e-9)
    assert sim.state.wall_vx[w] == pytest.approx(-vmax)
    assert sim.state.wall_x0[0] == -R  # the other wall is not servoed
    sim.servo_off()
    sim.run(5)
    assert sim.state.wall_vx[w] == 0.0


def test_wall_servo_reaches_the_target_stress(table: MaterialTable) -> None:
    # equilibrium of the disc pressed between the walls: load σ L on both, overlap σ L / (2 E*)
    sigma, length = 2e5, 2 * R
    sim, w = _disc_between_walls(table, 0.05 * R)
    sim.servo_walls([w], sigma, 0.2, 0.05, lengths=[length])
    sim.run(4000)
    s = sim.wall_stress(np.array([length, length]))
    assert s == pytest.approx([sigma, sigma], rel=1e-3)
    ov = (sim.state.x[0] + R) - sim.state.wall_x0[w]
    assert ov == pytest.approx(sigma * length / (2 * E_W), rel=1e-3)


def test_balance_measures_of_a_compressed_pair(table: MaterialTable) -> None:
    ov = 2e-6
    sim = _pair(table, ov)
    sim.state.vx[1] = 0.01  # KE from the stored velocity
    b, counts = sim.balance()
    f = E_SS * ov  # k_n = E* for equal discs
    assert b["strain_energy"] == pytest.approx(0.5 * f * ov, rel=1e-9)
    assert b["contact_force"] == pytest.approx(f, rel=1e-9)
    assert b["unbalanced_force"] == pytest.approx(f, rel=1e-9)  # both discs feel |F| = f
    assert b["kinetic_energy"] == pytest.approx(0.5 * sim.state.mass[1] * 0.01**2, rel=1e-12)
    assert b["disc_contacts"] == 1 and counts.tolist() == [1, 1]


def test_cell_stress_of_one_contact(table: MaterialTable) -> None:
    # Σ f·l = F_n d for one pair, in the cell of its midpoint only
    ov = 2e-6
    sim = _pair(table, ov)
    d = 2 * R - ov
    mid = 0.5 * d
    fd, eps, cnt = sim.cell_stress(mid - 1e-3, -1e-3, 1e-3, 2e-3, 2, 1)
    assert fd[0].tolist() == [0.0, pytest.approx(E_SS * ov * d, rel=1e-9)]
    assert eps[0, 1] == pytest.approx(ov / (2 * R), rel=1e-9) and cnt[0].tolist() == [0.0, 1.0]


def test_set_radii_can_keep_the_masses(table: MaterialTable) -> None:
    sim = _pair(table, 0.0)
    m = sim.state.mass.copy()
    sim.set_radii([1.1 * R, 1.1 * R], keep_mass=True)
    assert np.array_equal(sim.state.mass, m)
    sim.set_radii([1.1 * R, 1.1 * R])
    assert sim.state.mass == pytest.approx(m * 1.21)


def test_checkpoint_without_the_controls_still_restores(table: MaterialTable) -> None:
    # a checkpoint of the earlier layout (no growth/servo arrays, shorter iv/fp) continues the
    # same run bit for bit
    from mcsflow.engine.buffers import WALL_SERVO_FIELDS

    sim, _ = _disc_between_walls(table, -1e-6)
    sim.run(10)
    d = sim.get_state()
    old = {k: v for k, v in d.items() if k != "disc.dr"}
    for k in WALL_SERVO_FIELDS:
        del old[f"wall.{k}"]
    old["engine.iv"] = d["engine.iv"][:16]
    old["engine.fp"] = d["engine.fp"][:6]
    back = Simulation.from_state(old, table, threads=1)
    sim.run(10)
    back.run(10)
    assert np.array_equal(back.state.x, sim.state.x)
    assert math.isfinite(float(back.state.x[0]))
