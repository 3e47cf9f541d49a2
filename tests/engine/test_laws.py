"""Engine laws with a closed form: linear part and bond on one overlapped pair, no spurious
shear under rigid rotation, clump mass and inertia, a clump-disc collision, the critical step
and a running bond with φ̄ ≠ 0 (pfc-lpbm-and-ae.md §1, docs/engine.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.engine import BOND_INTACT, BOND_SHEAR, DemState, Simulation
from mcsflow.engine.kernels.contact_linear import linear_pair
from mcsflow.engine.kernels.contact_pbond import pbond_pair
from mcsflow.errors import RunError
from mcsflow.materials import MaterialTable
from tests.engine.helpers import pair_frame

R = 1.0e-3
RHO = 2650.0
HEAVY = 1.0e13  # kg/m³: discs whose prescribed motion the contact forces do not disturb


def test_linear_part_and_bond_act_together_on_an_overlapped_pair(table: MaterialTable) -> None:
    """A bonded pair installed with overlap δ0, then pressed by Δ more (normal) and slid by s
    (tangential, below the friction cap, spins held at 0): the contact force is the sum of
    both parts, F_n = k_n (δ0 + Δ) + k̄_n Ā Δ and F_s = (k_s + k̄_s Ā) s, with k_n = E*,
    k_s = E*/κ*, k̄_n = E*/(2R), Ā = 2λ̄R (Table 2 sand-sand; equal discs, t = 1 m); Δ and s
    are read from the positions. The discs are made heavy (ρ = 1e13 kg/m³) so that the
    contact forces do not disturb the prescribed motion (Δv/v ≈ 1e-9 per step)."""
    lam, ov0 = 0.5, 1.0e-6
    st = DemState.from_arrays([0.0, 2.0 * R - ov0], [0.0, 0.0], [R, R], density=HEAVY)
    sim = Simulation(st, table, damping=0.0, dt=1e-7)
    sim.install_bonds([0], [1], [lam], [1e30], [1e30])
    e, kap = table[0].emod, table[0].kratio
    kn, ks = e, e / kap
    area = 2.0 * lam * R
    knb, ksb = e / (2.0 * R) * area, e / (2.0 * R) / kap * area
    dn, dsl = 4.0e-7, 1.0e-7
    n = 20  # drive j by about (−Δ, s) in n steps of prescribed velocity
    for _ in range(n):
        st.vx[:] = [0.0, -dn / (n * sim.dt)]
        st.vy[:] = [0.0, dsl / (n * sim.dt)]
        st.omega[:] = 0.0
        sim.run(1)
    c = sim.contacts()
    assert c["bonded"].tolist() == [True]
    fn, fs = pair_frame(sim, 0)
    d = math.hypot(st.x[1] - st.x[0], st.y[1] - st.y[0])
    ovl = 2.0 * R - d
    slid = float(st.y[1] - st.y[0])
    # driven exactly, up to the centre distance's s²/(2d) ≈ 2.5e-12 m from the sliding
    assert ovl - ov0 == pytest.approx(dn, rel=1e-4) and slid == pytest.approx(dsl, rel=1e-6)
    # the bond integrates v_n Δt along the turning normal (s/d ≈ 5e-5 rad), the linear part
    # reads the overlap: the two agree to (s/d)² here
    assert fn == pytest.approx(kn * ovl + knb * (ovl - ov0), rel=1e-6)
    # the shear springs integrate v_t Δt along the turning tangent, y − y0 is the straight
    # offset: they differ by 1.05e-4 of F_s here (measured), from the 5e-5 rad of turning
    assert fs == pytest.approx((ks + ksb) * slid, rel=3e-4)
    assert fn > 1.1 * kn * ovl and fs > 1.4 * ks * slid  # both parts matter here
    assert float(st.bond_fn[0]) == pytest.approx(-knb * (ovl - ov0), rel=1e-4)
    assert abs(fs) < table[0].friction * kn * ovl  # the linear part sticks


def _rigid_spin(om: float, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocities of a rigid rotation at ω about the origin: v = ω × r."""
    return -om * y, om * x


@pytest.mark.parametrize("angle", [0.0, 0.7, 2.9])
def test_no_shear_increment_under_rigid_rotation_kernels(angle: float) -> None:
    """Linear contact and parallel bond of a pair rotating rigidly (v = ω × r for both centres,
    both spins ω): the relative tangential velocity at the contact is zero, so neither shear
    force changes; the old shear force is carried along the turned tangent."""
    ri, rj, ov = R, 0.8 * R, 1.0e-6
    d = ri + rj - ov
    x = np.array([0.0, d * math.cos(angle)])
    y = np.array([0.0, d * math.sin(angle)])
    x -= x.mean()
    y -= y.mean()
    om = 250.0
    vx, vy = _rigid_spin(om, x, y)
    omega = np.full(2, om)
    r = np.array([ri, rj])
    mat = np.zeros(2, dtype=np.int64)
    emod, kratio, fric = np.full(4, 1.5e9), np.full(4, 1.2), np.full(4, 0.7)
    dt = 1e-7
    fs_old = 0.3
    fs, fx, fy, _, _ = linear_pair(0, 1, fs_old, dt, x, y, vx, vy, omega, r, mat, emod, kratio,
                                   fric)  # fmt: skip
    step_incr = emod[0] / kratio[0] * om * d * dt  # what forgetting the spin term would add
    assert abs(fs - fs_old) < 1e-9 * step_incr
    nx, ny = math.cos(angle), math.sin(angle)
    assert fx * -ny + fy * nx == pytest.approx(fs_old, rel=1e-12)  # shear along the new t
    one = np.zeros(1, dtype=np.int64)
    b_h = np.array([[0.0, 0.2, 0.0]])  # F̄_n, F̄_s, M̄
    out = pbond_pair(0, dt, one, one + 1, np.array([0.5 * rj]), np.array([1e12]),
                     np.array([1e12 / 1.2]), np.array([1e30]), np.array([1e30]),
                     np.zeros(1, dtype=np.uint8), np.zeros(1), np.ones(1), b_h, x, y, vx, vy,
                     omega, r)  # fmt: skip
    fn_b, fs_b, m_b = out[0], out[1], out[2]
    bond_incr = 1e12 / 1.2 * rj * om * d * dt
    assert abs(fs_b - 0.2) < 1e-9 * bond_incr
    assert abs(fn_b) < 1e-9 * bond_incr and m_b == 0.0


def test_bonded_pair_spinning_rigidly_keeps_zero_shear(table: MaterialTable) -> None:
    """A bonded pair turning a quarter revolution as one rigid body (bond pre-stretched to the
    centripetal force): the bond's shear force and moment stay at round-off, far below the
    k̄_s Ā ω d Δt per step that a missing spin term would add."""
    lam, om, gap = 1.0, 400.0, 1.0e-7  # across a gap: the linear part never touches
    m = RHO * math.pi * R * R
    knb_a = table[0].emod / (2.0 * R) * (2.0 * lam * R)
    ksb_a = knb_a / table[0].kratio
    # stretch δ with k̄_n Ā δ = m ω² (R + δ/2): the rigid rotation is a steady state
    arm = R + 0.5 * gap
    delta = m * om * om * arm / (knb_a - 0.5 * m * om * om)
    sim = _spun_pair(table, lam, om, delta, gap)
    st = sim.state
    quarter = int(0.5 * math.pi / om / sim.dt)
    fs_max = m_max = 0.0
    for _ in range(quarter // 50):
        sim.run(50)
        fs_max = max(fs_max, abs(float(st.bond_fs[0])))
        m_max = max(m_max, abs(float(st.bond_m[0])))
    angle = math.atan2(st.y[1] - st.y[0], st.x[1] - st.x[0])
    assert angle == pytest.approx(0.5 * math.pi, abs=0.02)
    assert st.bond_state[0] == BOND_INTACT
    # a missing spin term would add k̄_s Ā ω d Δt (≈ 260 N) every step; what is left
    # (≈ 1e-4 N) comes from the discrete radial breathing of the bond (≈ 1e-9 m)
    spurious = ksb_a * om * 2.0 * arm * sim.dt
    assert fs_max < 1e-5 * spurious
    assert m_max < 1e-5 * spurious * R
    assert float(st.bond_fn[0]) > 0.0 and np.all(sim.contact_counts(walls=False) == 1)


def _spun_pair(table: MaterialTable, lam: float, om: float, delta: float, gap: float) -> Simulation:
    """Two discs bonded across ``gap`` whose bond already carries the tension k̄_n Ā δ (opened
    by δ in one prescribed step), then set rotating rigidly at ω."""
    h = R + 0.5 * gap
    st = DemState.from_arrays([-h, h], [0.0, 0.0], [R, R], density=RHO)
    sim = Simulation(st, table, damping=0.0, safety=0.2)
    sim.install_bonds([0], [1], [lam], [1e30], [1e30])
    # open by δ at constant speed over 1 step: the bond force increment is k̄_n Ā δ
    st.vx[:] = [-0.5 * delta / sim.dt, 0.5 * delta / sim.dt]
    sim.run(1)
    x, y = st.x - st.x.mean(), st.y - st.y.mean()
    st.vx[:], st.vy[:] = _rigid_spin(om, x, y)
    st.omega[:] = om
    return sim


def test_clump_mass_and_inertia_parallel_axis() -> None:
    """Three member discs (radii R, R/2, R/2 at (0,0), (3R/2, 0), (0, 3R/2)): mass
    m = ρπ(R² + 2(R/2)²) = 1.5 ρπR², centre at (m₂·1.5R/m, same), inertia Σ(m_k r_k²/2 + m_k d_k²)
    about that centre — worked out here by hand, not by the builder's formula."""
    x = [0.0, 1.5 * R, 0.0]
    y = [0.0, 0.0, 1.5 * R]
    r = [R, 0.5 * R, 0.5 * R]
    st = DemState.from_arrays(x, y, r, density=RHO, clump=[0, 0, 0])
    m1 = RHO * math.pi * R * R
    m2 = m1 / 4.0
    mass = m1 + 2.0 * m2
    cx = m2 * 1.5 * R / mass  # = R / 4
    assert cx == pytest.approx(0.25 * R, rel=1e-15)
    own = 0.5 * m1 * R * R + 2.0 * 0.5 * m2 * (0.5 * R) ** 2
    d1 = 2.0 * cx * cx  # big disc at (0, 0), centre at (R/4, R/4)
    d2 = (1.5 * R - cx) ** 2 + cx * cx
    inertia = own + m1 * d1 + 2.0 * m2 * d2  # (9/16 + 2/16 + 13/16) m1 R²
    assert inertia == pytest.approx(1.5 * m1 * R * R, rel=1e-12)
    assert st.clump_mass[0] == pytest.approx(mass, rel=1e-14)
    assert (st.clump_x[0], st.clump_y[0]) == pytest.approx((cx, cx), rel=1e-14)
    assert st.clump_inertia[0] == pytest.approx(inertia, rel=1e-12)


def test_clump_disc_collision_conserves_momentum_and_angular_momentum(
    table: MaterialTable,
) -> None:
    """A free disc hits an L-shaped clump off its centre (friction on, no damping): linear
    momentum and angular momentum about the origin (orbital m r × v of the disc and the clump
    centre + I ω of each body) are the same after the collision; the clump leaves spinning."""
    st = DemState.from_arrays(
        [0.0, 1.5 * R, 0.0, -1.75 * R],
        [0.0, 0.0, 1.5 * R, 1.2 * R],
        [R, 0.5 * R, 0.5 * R, 0.7 * R],
        density=RHO,
        clump=[0, 0, 0, -1],
    )
    st.vx[3], st.vy[3] = 0.3, -0.05
    sim = Simulation(st, table, damping=0.0, safety=0.1)

    def momenta() -> tuple[float, float, float]:
        d = 3
        md = float(st.mass[d])
        mc = float(st.clump_mass[0])
        px = md * st.vx[d] + mc * st.clump_vx[0]
        py = md * st.vy[d] + mc * st.clump_vy[0]
        lz = md * (st.x[d] * st.vy[d] - st.y[d] * st.vx[d]) + st.inertia[d] * st.omega[d]
        lz += mc * (st.clump_x[0] * st.clump_vy[0] - st.clump_y[0] * st.clump_vx[0])
        lz += st.clump_inertia[0] * st.clump_omega[0]
        return float(px), float(py), float(lz)

    p0 = momenta()
    touched = 0
    for _ in range(10000):
        sim.run(5)
        if sim.contacts()["i"].size:
            touched += 1
        elif touched:
            break
    assert touched > 4
    p1 = momenta()
    scale = float(st.mass[3]) * 0.3
    assert p1[0] == pytest.approx(p0[0], abs=1e-12 * scale)
    assert p1[1] == pytest.approx(p0[1], abs=1e-12 * scale)
    assert p1[2] == pytest.approx(p0[2], abs=1e-9 * scale * R)
    assert abs(st.clump_omega[0]) > 1.0  # the off-centre hit spun the clump


def test_critical_step_value_against_its_formula(table: MaterialTable) -> None:
    """Δt_crit of an overlapped bonded pair of equal discs (λ̄ = 1), worked by hand:
    k_tran = max(k_n, k_s) + max(k̄_n, k̄_s) Ā = E* + E*,
    k_rot = k_s a² + k̄_s Ā a² + k̄_n Ī with a = R − δ/2 the lever to the contact point,
    Δt_crit = min(√(m / k_tran), √(I / k_rot)) (docs/engine.md; PFC's per-body estimate)."""
    lam, ov = 1.0, 1.0e-6
    st = DemState.from_arrays([0.0, 2.0 * R - ov], [0.0, 0.0], [R, R], density=RHO)
    sim = Simulation(st, table, damping=0.0)
    sim.install_bonds([0], [1], [lam], [1e30], [1e30])
    e, kap = table[0].emod, table[0].kratio
    m = RHO * math.pi * R * R
    inertia = 0.5 * m * R * R
    rb = lam * R
    area, ibar = 2.0 * rb, 2.0 / 3.0 * rb**3
    knb, ksb = e / (2.0 * R), e / (2.0 * R) / kap
    a = R - 0.5 * ov
    k_tran = e + knb * area
    k_rot = (e / kap) * a * a + ksb * area * a * a + knb * ibar
    want = min(math.sqrt(m / k_tran), math.sqrt(inertia / k_rot))
    assert math.sqrt(inertia / k_rot) < math.sqrt(m / k_tran)  # rotation sets it here
    assert sim.critical_timestep() == pytest.approx(want, rel=1e-12)
    # the same pair as two rings (I × 100): now translation sets it, √(m / k_tran)
    st.inertia[:] *= 100.0
    assert sim.critical_timestep() == pytest.approx(math.sqrt(m / k_tran), rel=1e-12)


def test_explicit_scheme_is_stable_at_the_critical_step(table: MaterialTable) -> None:
    """A disc resting on a wall under gravity is one spring k = 2E*; the reported critical step
    is the rotational √(I/(k_s R²)) = √(0.6 m/k) here (κ* = 1.2), inside the central-difference
    limit 2 √(m/k). Run at it, started 0.2 static overlaps off equilibrium, the oscillation
    keeps the discrete scheme's invariant amplitude 0.2 δ / √(1 − (ωΔt/2)²) (ω² = k/m)."""
    g = 1.0e4
    m = RHO * math.pi * R * R
    k = 2.0 * table["wall"].emod
    ov = m * g / k
    one = DemState.from_arrays([0.0], [R - 1.2 * ov], [R], density=RHO)
    one.add_wall(-5 * R, 0.0, 5 * R, 0.0)
    sim = Simulation(one, table, damping=0.0, gravity=(0.0, -g))
    crit = math.sqrt(m / k)
    assert sim.critical_timestep() == pytest.approx(math.sqrt(0.6) * crit, rel=1e-12)
    sim.dt = sim.critical_timestep()
    wdt = sim.dt / crit
    worst = 0.0
    for _ in range(400):
        sim.run(1)
        worst = max(worst, abs(float(one.y[0]) - (R - ov)))
    bound = 0.2 * ov / math.sqrt(1.0 - (0.5 * wdt) ** 2)
    assert 0.2 * ov <= worst <= bound * (1 + 1e-6)


def _pair_normal_mode(table: MaterialTable, factor: float, steps: int) -> tuple[float, float]:
    """Largest change of the gap [m] of an undamped bonded pair (rings, so translation sets the
    estimate; a gap, so the bond is the only spring) started in its normal mode with amplitude A,
    and A [m], at Δt = factor × estimate."""
    gap = 1.0e-6
    st = DemState.from_arrays([0.0, 2.0 * R + gap], [0.0, 0.0], [R, R], density=RHO)
    st.inertia[:] *= 100.0
    sim = Simulation(st, table, damping=0.0)
    sim.install_bonds([0], [1], [1.0], [1e30], [1e30])
    m = float(st.mass[0])
    k = table[0].emod / (2.0 * R) * 2.0 * R  # k̄_n Ā, λ̄ = 1
    crit = sim.critical_timestep()
    assert crit == pytest.approx(math.sqrt(m / k), rel=1e-12)
    sim._fp[0] = factor * crit  # past the refusal on purpose for factors above √2
    amp = 0.05 * gap
    u = 0.5 * amp * math.sqrt(2.0 * k / m)  # relative speed 2u = A ω, ω² = 2k/m
    st.vx[:] = [-u, u]
    d0 = float(st.x[1] - st.x[0])
    worst = 0.0
    for _ in range(steps):
        sim.run(1)
        worst = max(worst, abs(float(st.x[1] - st.x[0]) - d0))
    return worst, amp


def test_pair_is_stable_up_to_root_two_times_the_estimate(table: MaterialTable) -> None:
    """Two equal discs on one spring k: each body's estimate is √(m/k), the relative mode has
    ω² = 2k/m, so central differences are stable up to Δt = 2/ω = √2 √(m/k) — the bound
    ``STABLE_FACTOR`` that a run may step up to, tight for this pair. At 1.40 the amplitude keeps
    the scheme's invariant A / √(1 − (ωΔt/2)²) ≈ 7.1 A; at 1.44 it grows until the run stops."""
    from mcsflow.config.engine import STABLE_FACTOR

    assert abs(STABLE_FACTOR - math.sqrt(2.0)) < 1e-15
    worst, amp = _pair_normal_mode(table, 1.40, 2000)
    wdt = 1.40 * math.sqrt(2.0)
    assert amp <= worst <= 1.05 * amp / math.sqrt(1.0 - (0.5 * wdt) ** 2)
    with pytest.raises(RunError, match="ran away"):  # ×1.46 a step: past 1000 m/s in 40
        _pair_normal_mode(table, 1.44, 40)


def test_running_bond_with_friction_angle(table: MaterialTable) -> None:
    """A bond (φ̄ = 30°) pressed to σ̄ ≈ −2 MPa, then sheared with the normal held: it breaks
    in shear once τ̄ = |F̄_s|/Ā ≥ pb_coh − (F̄_n/Ā) tan φ̄ (compression raises the strength to
    ≈ 2 + 2 tan 30° = 3.15 MPa), not at pb_coh = 2 MPa; every earlier step is below that
    running strength. The motion is prescribed (heavy discs, velocities set before each step)."""
    lam, coh, phi = 0.5, 2.0e6, 30.0
    st = DemState.from_arrays([0.0, 2.0 * R], [0.0, 0.0], [R, R], density=HEAVY)
    sim = Simulation(st, table, damping=0.0, dt=1e-7)
    sim.install_bonds([0], [1], [lam], [1e30], [coh], phi=phi)
    area = 2.0 * lam * R
    tanphi = math.tan(math.radians(phi))
    knb = table[0].emod / (2.0 * R)
    close = 2.0e6 / knb / 100  # per step: 100 steps to σ̄ = −2 MPa
    for _ in range(100):
        st.vx[:] = [0.0, -close / sim.dt]
        st.vy[:] = st.omega[:] = 0.0
        sim.run(1)
    assert float(st.bond_fn[0]) / area == pytest.approx(-2.0e6, rel=1e-6)
    broke = False
    fs = 0.0
    for _ in range(5000):
        fs = float(st.bond_fs[0])
        st.vx[:] = st.omega[:] = 0.0
        st.vy[:] = [0.0, 2e-8 / sim.dt]  # 2e-8 m per step: τ̄ rises ~0.012 MPa per step
        sim.run(1)
        if st.bond_state[0] != BOND_INTACT:
            broke = True
            break
        assert abs(float(st.bond_fs[0])) / area < coh - float(st.bond_fn[0]) / area * tanphi
    assert broke and st.bond_state[0] == BOND_SHEAR
    cr = sim.drain_cracks(final=True)
    sig, tau = float(cr["fn"][0]) / area, abs(float(cr["fs"][0])) / area
    # still pressed: the normal turned by s/d ≈ 2.5e-3 rad while sliding, (s/d)² d k̄_n ≈ 0.3 %
    assert sig == pytest.approx(-2.0e6, rel=1e-2)
    assert tau >= coh - sig * tanphi
    assert tau > 1.5 * coh  # far above the strength φ̄ = 0 would give
    # the step before was below its running strength (checked above) and the break came
    # within one step of loading of it: τ̄ rose by less than 0.02 MPa in that step
    assert tau - abs(fs) / area < 0.02e6
