"""Final frictional relaxation on the engine (genesis stage 4): friction, fixed spin, criteria."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.materials import load_table
from mcsflow.specimen.packing import GenesisPacker, PackingParams
from mcsflow.specimen.placement import place_discs
from mcsflow.specimen.settle import SettleParams, genesis_table, scaled_density, settle

SIGMA0 = 5e4


def test_genesis_table_sets_friction_on_disc_classes_only() -> None:
    t = load_table()
    g = genesis_table(t, 0.3)
    assert g.column("friction").tolist() == [0.3, 0.3, 0.3, t["wall"].friction]
    assert genesis_table(t, None) is t
    assert g.column("emod").tolist() == t.column("emod").tolist()


def test_scaled_density_gives_free_discs_the_median_mass() -> None:
    r = np.array([1.0, 2.0, 3.0, 0.5])
    rho = np.full(4, 2650.0)
    free = np.array([True, True, True, False])
    out = scaled_density(r, rho, free)
    m = out * r**2
    assert m[:3] == pytest.approx([2650.0 * 4.0, 2650.0 * 4.0, 2650.0 * 9.0])  # median r = 2
    assert out[3] == 2650.0  # clump members keep their density


@pytest.fixture(scope="module")
def servoed() -> GenesisPacker:
    """100 frictionless discs grown and servo-controlled to 0.05 MPa (stages 1-2)."""
    rng = np.random.default_rng(4)
    w = h = 2e-3
    r = rng.uniform(5e-5, 1e-4, 100)
    r *= math.sqrt(0.84 * w * h / (math.pi * np.sum(r**2)))
    r = np.sort(r)[::-1]
    none = np.zeros(0)
    x, y = place_discs(0.7 * r, none, none, none, w, h, rng)
    p = PackingParams(growth_steps=1000, isotropic_stress=SIGMA0, stress_tolerance=0.2)
    pk = GenesisPacker(x, y, 0.7 * r, 2650.0, none, none, 1e-5, np.zeros(0, np.int64),
                       2710.0, w, h, load_table(), p, threads=1)  # fmt: skip
    pk.grow(r)
    pk.servo_on()
    pk.cycle_until(20000, stress=True, ke_only=True)
    return pk


def _settle(pk: GenesisPacker, **kw: object):  # type: ignore[no-untyped-def]
    n = pk.x.size
    params = SettleParams(threads=1, **kw)  # type: ignore[arg-type]
    return settle(pk.x, pk.y, pk.r, np.zeros(n, np.int64), np.full(n, -1, np.int64),
                  np.full(n, 2650.0), pk.walls, load_table(), params)  # fmt: skip


def test_settle_reaches_both_limits_with_the_spin_fixed(servoed: GenesisPacker) -> None:
    res = _settle(servoed)
    st = res.stats
    assert st["converged"]
    assert st["final"]["ke_ratio"] < 1e-4 and st["final"]["unbalanced_ratio"] < 1e-2
    assert st["start"]["unbalanced_ratio"] > st["final"]["unbalanced_ratio"]
    assert st["max_disc_rotation"] < 1e-20  # spin fixed
    for k in ("stress_x", "stress_y"):  # the servo holds the stress near σ0
        assert abs(st["final"][k] - SIGMA0) < 0.5 * SIGMA0
    # discs move only by a small fraction of their radii while settling
    assert np.max(np.hypot(res.x - servoed.x, res.y - servoed.y)) < 0.2 * servoed.r.min()


def test_free_spin_lets_discs_roll(servoed: GenesisPacker) -> None:
    res = _settle(servoed, fix_spin=False, max_steps=400)
    assert res.stats["max_disc_rotation"] > 1e-9


def test_settle_is_deterministic(servoed: GenesisPacker) -> None:
    a = _settle(servoed, max_steps=600)
    b = _settle(servoed, max_steps=600)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
    assert a.stats["steps"] == b.stats["steps"]


def test_contact_pressure_of_a_squeezed_pair() -> None:
    from mcsflow.engine import DemState, Simulation
    from mcsflow.specimen.settle import contact_pressure

    r, ov = 1e-4, 1e-7
    d = 2 * r - ov
    st = DemState.from_arrays([0.0, d], [0.0, 0.0], [r, r])
    box = 2e-3
    st.add_wall(-box / 2, -box / 2, -box / 2, box / 2)
    st.add_wall(box / 2, box / 2, box / 2, -box / 2)
    st.add_wall(box / 2, -box / 2, -box / 2, -box / 2)
    st.add_wall(-box / 2, box / 2, box / 2, box / 2)
    sim = Simulation(st, load_table(), damping=0.0, threads=1, taps=False)
    k = 2 * r * load_table()["sand_sand"].emod / (2 * r)  # k_n = 2 min(R) E* / (R1 + R2)
    assert contact_pressure(sim) == pytest.approx(k * ov * d / (2 * box * box), rel=1e-9)


def test_unconverged_relaxation_keeps_the_hand_off() -> None:
    from pathlib import Path

    from mcsflow.config import load_study
    from mcsflow.specimen.build import build_specimen

    root = Path(__file__).resolve().parents[2]
    study = load_study(root / "tests/run/small_study.toml").with_overrides(
        **{"packing.relax_max_steps": 1, "packing.check_every": 1}
    )
    spec = build_specimen(study)
    pk = spec.attrs["packing"]
    assert pk["relaxation"]["steps"] == 1
    assert pk["converged"] is False and pk["relaxation"]["kept"] is False
    # the stored state is the frictionless hand-off: its measures, walls and porosity
    for k in ("ke_ratio", "unbalanced_ratio", "stress_x", "stress_y"):
        assert pk["final"][k] == pk["handoff"][k]
    assert pk["final"]["porosity"] == pytest.approx(pk["handoff"]["porosity"], rel=1e-12)
