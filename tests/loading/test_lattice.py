"""A bonded lattice of known stiffness through the real loading protocol and probe
(:class:`mcsflow.loading.uniaxial.UniaxialTest`): modulus and Poisson's ratio in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.config.loading import LoadingConfig
from mcsflow.engine import BOND_INTACT, DemState, Simulation
from mcsflow.loading.uniaxial import UniaxialTest, specimen_body, specimen_width
from mcsflow.materials import MaterialTable, load_table

R = 1.0e-3
RHO = 2650.0
LAM = 0.5  # bond radius multiplier λ̄
ROWS = 9  # rows of discs (odd: the top row is like the bottom one)
N = 8  # discs in the even rows; the odd rows hold N + 1


def _lattice(table: MaterialTable) -> tuple[Simulation, int]:
    """The lattice of :func:`test_lattice_modulus_and_poisson_ratio` between two platens, plus
    one loose disc flying away to the right; returns the simulation and the loose disc's id."""
    d = 2.0 * R
    h = math.sqrt(3.0) * R
    xs, ys = [], []
    for row in range(ROWS):
        if row % 2 == 0:
            xs += [k * d for k in range(N)]
        else:
            xs += [-0.5 * d + k * d for k in range(N + 1)]
        ys += [row * h] * (N + (row % 2))
    loose = len(xs)
    xs.append(N * d + 12.0 * R)
    ys.append(0.5 * (ROWS - 1) * h)
    st = DemState.from_arrays(xs, ys, np.full(len(xs), R), density=RHO)
    top = (ROWS - 1) * h + R
    st.add_wall(-4.0 * d, -R, (N + 4) * d, -R)  # bottom platen, touching the bottom row
    st.add_wall(-4.0 * d, top, (N + 4) * d, top)  # top platen
    st.vx[loose] = 2.0  # m/s: knocked loose, it keeps flying (no gravity)
    sim = Simulation(st, table, damping=0.7, safety=0.8)
    i, j = sim.candidate_pairs(gap=1e-3 * R)
    oblique = np.abs(st.y[j] - st.y[i]) > 0.5 * h
    sim.install_bonds(i[oblique], j[oblique], LAM, 1e30, 1e30)
    return sim, loose


def test_lattice_modulus_and_poisson_ratio() -> None:
    """Equal sand discs (R, Table 2: E* = 1.5 GPa, κ* = 1.2, μ = 0.7) on a triangular lattice
    with horizontal rows, every neighbour touching: 9 rows, 8 discs in the even rows from x = 0,
    9 in the odd rows from x = −R, so all four edges are flat or zig-zag in the way that keeps
    a homogeneous strain in equilibrium. The oblique (±60°) pairs are bonded (λ̄ = 0.5); the
    horizontal pairs are not. Frictionless platens (Table 2 wall: μ = 0, k_w = 2E*) close at
    0.0025 m/s each; no side walls.

    Pair stiffnesses (t = 1 m): linear k_n = E*, k_s = E*/κ*; bond k̄_n Ā = λ̄E*, k̄_s Ā =
    λ̄E*/κ*. Under a homogeneous strain (ε_xx, ε_yy), no rotation, a pair along n = (cos θ,
    sin θ) of length d = 2R shortens by d n·ε·n and slides by d t·ε·n.

    Which pairs open: the horizontal pairs stretch by d ε_xx > 0 under the lateral expansion,
    so their linear contact opens and carries nothing (no tension in the linear part); that is
    why they are left unbonded (a bond there would pull on the free zig-zag edges, whose even-row
    discs lack the 120°/240° neighbours, and spoil the homogeneous solution). The oblique pairs
    close by d (ε_xx + 3ε_yy)/4 < 0 and carry linear part + bond, K_n = (1 + λ̄)E*,
    K_t = K_n/κ*; their linear part sticks, |F_s|/F_n = √3(1 + ν)/((3 − ν)κ*) = 0.58 < μ.

    Zero lateral stress makes each oblique pair's x-force vanish, F_n cos 60° = F_t sin 60°:
    ν = −ε_xx/ε_yy = 3(K_n − K_t)/(K_n + 3K_t) = 3(κ* − 1)/(κ* + 3) = 1/7. With that, every disc
    (edges included) is in equilibrium; each oblique pair carries Y = K_n d e (3 − ν)/(2√3)
    vertically (e = −ε_yy), two of them cross a horizontal cut per period d:
    σ = 2Y/d = E_l e with E_l = K_n (3 − ν)/√3, and each platen disc is pressed by 2Y.

    The probe sees (docs: σ from the platen force over the body width, ε from the platen gap):
    - width w = N d (1 + ε_xx) + 2R, so σ_m = 2NY/w = σ N/(N + 1) and ε_l = ε_xx N/(N + 1);
    - gap g0 = (ROWS − 1) h + 2R (h = √3 R), closing by (ROWS − 1) h e + 2 δ_w, with the platen
      overlap δ_w = 2Y/k_w: ε_m = e [(ROWS − 1) h + 2 K_n d (3 − ν)/(√3 k_w)] / g0.
    So E_m = σ_m/ε_m = E_l N/(N + 1) g0 / [(ROWS − 1) h + 2K_n d(3 − ν)/(√3 k_w)] and
    ν_m = ε_l/ε_m = ν N/(N + 1) g0 / [same]; both slopes are fitted over ε = 0.15-0.5 ‰ (the
    lag of the moving platens shifts σ(ε) but not its slope) and must hold to 1 %. Measured:
    E_m within 0.02 %, ν_m within 0.3 % — the small-strain theory leaves out the turning of the
    pairs (O(ε)), and ν, a difference of stiffnesses, amplifies it about sixfold
    (dν/dr · r/ν = −5.7 for r = K_t/K_n); twice the platen speed doubles that part.
    The loose disc, flying off to the right, must be left out of the width.
    """
    table = load_table()
    e_star, kappa = table[0].emod, table[0].kratio
    assert table[0].friction == 0.7 and table["wall"].friction == 0.0
    sim, loose = _lattice(table)
    cfg = LoadingConfig(
        platen_speed=0.0025, platen_ramp_strain=0.0, relax_steps=0, strain_limit=0.01
    )
    test = UniaxialTest(sim, cfg, bottom=0, top=1)
    test.prepare()
    assert test.width0 == pytest.approx(N * 2.0 * R + 2.0 * R, rel=1e-12)
    probes = []
    while True:
        sim.run(50)
        p = test.probe(energies=False)
        probes.append(p)
        if p.strain >= 0.5e-3:
            break
    strain = np.array([p.strain for p in probes])
    stress = np.array([p.stress for p in probes])
    lateral = np.array([p.lateral_strain for p in probes])
    use = strain >= 0.15e-3
    e_fit = np.polyfit(strain[use], stress[use], 1)[0]
    nu_fit = np.polyfit(strain[use], lateral[use], 1)[0]

    nu = 3.0 * (kappa - 1.0) / (kappa + 3.0)
    k_n = (1.0 + LAM) * e_star
    k_w = 2.0 * table["wall"].emod
    d, h = 2.0 * R, math.sqrt(3.0) * R
    e_l = k_n * (3.0 - nu) / math.sqrt(3.0)
    g0 = (ROWS - 1) * h + 2.0 * R
    chain = (ROWS - 1) * h + 2.0 * k_n * d * (3.0 - nu) / (math.sqrt(3.0) * k_w)
    e_m = e_l * N / (N + 1) * g0 / chain
    nu_m = nu * N / (N + 1) * g0 / chain
    assert e_fit == pytest.approx(e_m, rel=0.01)
    assert nu_fit == pytest.approx(nu_m, rel=0.01)

    s = sim.state
    assert np.all(s.bond_state == BOND_INTACT)
    body = specimen_body(sim)
    assert not body[loose] and np.all(np.delete(body, loose))
    assert s.x[loose] - np.max(np.delete(s.x, loose)) > 10.0 * R  # far out: it would count
    lattice_x = np.delete(s.x, loose)
    assert specimen_width(sim) == pytest.approx(np.ptp(lattice_x) + 2.0 * R, rel=1e-12)
    # the horizontal pairs opened (no contact across them), the oblique ones carry load
    c = sim.contacts()
    pair = c["j"] >= 0
    dy = s.y[c["j"][pair]] - s.y[c["i"][pair]]
    assert np.all(np.abs(dy) > 0.5 * h) and np.all(c["bonded"][pair])
