"""Materials: Table 2 defaults, deformability method, eqs 14-16."""

from __future__ import annotations

import numpy as np
import pytest

from mcsflow import materials as m
from mcsflow.config.materials import MaterialsConfig
from mcsflow.errors import ConfigError


def test_table2_defaults() -> None:
    t = m.load_table()
    ss, sc, cc = t["sand_sand"], t["sand_calcite"], t["calcite_calcite"]
    assert (ss.emod, ss.kratio, ss.friction) == (1.5e9, 1.2, 0.7)
    assert (sc.emod, sc.kratio, sc.friction) == (0.85e9, 2.5, 0.5)
    assert (cc.emod, cc.kratio, cc.friction) == (1.25e9, 2.5, 0.5)
    assert (ss.pb_ten_mean, ss.pb_ten_std, ss.pb_coh_mean, ss.pb_coh_std) == (
        13.5e6,
        1.0e6,
        15.5e6,
        1.5e6,
    )
    assert (sc.pb_ten_mean, sc.pb_coh_mean) == (17.5e6, 24.5e6)
    assert (cc.pb_ten_mean, cc.pb_coh_mean) == (14.5e6, 17.5e6)
    assert ss.radius_multiplier == (0.25, 0.5)
    assert sc.radius_multiplier == cc.radius_multiplier == (0.5, 0.5)
    assert t[m.ContactClass.SAND_CALCITE] is sc
    np.testing.assert_array_equal(t.column("emod")[:3], [1.5e9, 0.85e9, 1.25e9])


def test_contact_class_from_materials() -> None:
    got = m.contact_class([0, 0, 1, 1], [0, 1, 0, 1])
    np.testing.assert_array_equal(got, [0, 1, 1, 2])
    with pytest.raises(ValueError, match="material ids"):
        m.contact_class([2], [0])


def test_deformability_disc_disc() -> None:
    e, r1, r2 = 1.5e9, 1e-4, 3e-4
    kn = m.linear_kn(e, r1, r2)
    # k_n = A E / L with A = 2 min(R) t, L = R1 + R2
    assert kn == pytest.approx(2 * r1 * e / (r1 + r2), rel=1e-15)
    # equal radii: k_n = E t, independent of R
    assert m.linear_kn(e, 2e-4, 2e-4, thickness=1.0) == pytest.approx(e)
    assert m.linear_kn(e, 2e-4, 2e-4, thickness=0.5) == pytest.approx(0.5 * e)
    assert m.linear_ks(kn, 1.2) == pytest.approx(kn / 1.2)


def test_deformability_disc_wall_and_bond() -> None:
    e = 1.25e9
    assert m.linear_kn(e, 1e-4) == pytest.approx(2 * e)  # A = 2Rt, L = R
    assert m.bond_kn(e, 1e-4, 3e-4) == pytest.approx(e / 4e-4)
    assert m.bond_ks(10.0, 2.5) == pytest.approx(4.0)
    rb, area, inertia = m.bond_section(0.5, 1e-4, 3e-4)
    assert rb == pytest.approx(5e-5)
    assert area == pytest.approx(1e-4)
    assert inertia == pytest.approx(2 / 3 * 5e-5**3)


def test_eq14_both_ways() -> None:
    # paper-equations.md: ν = 0.17 → k_n/k_s ≈ 1.16; ν = 0.31 → ≈ 2.34
    assert m.kratio_from_poisson(0.17) == pytest.approx(1.16, abs=0.005)
    assert m.kratio_from_poisson(0.31) == pytest.approx(2.34, abs=0.005)
    for k in (0.8, 1.2, 2.5, 4.0):
        assert m.kratio_from_poisson(m.poisson_from_kratio(k)) == pytest.approx(k, rel=1e-14)
    with pytest.raises(ValueError):
        m.poisson_from_kratio(0.0)


def test_eq15_and_eq16() -> None:
    assert m.damping_from_quality(100.0) == pytest.approx(0.0157, abs=5e-5)
    assert m.quality_from_damping(m.damping_from_quality(37.0)) == pytest.approx(37.0)
    # sand: E = 1.5 GPa, ν = 0.17, ρ = 2650 → 492 m/s
    assert m.shear_wave_speed(1.5e9, 0.17, 2650.0) == pytest.approx(492.0, abs=0.5)


def test_overrides_and_bad_table(tmp_path) -> None:
    cfg = MaterialsConfig.model_validate({"sand_calcite": {"emod": 1e9, "friction": 0.3}})
    t = m.table_from_config(cfg)
    assert t["sand_calcite"].emod == 1e9
    assert t["sand_calcite"].friction == 0.3
    assert t["sand_calcite"].kratio == 2.5  # untouched
    assert t["sand_sand"] == m.load_table()["sand_sand"]
    with pytest.raises(ConfigError, match=r"materials\.table: no such file"):
        m.load_table(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sand_sand]\nemod = 1.0\n")
    with pytest.raises(ConfigError, match=r"sand_sand\.kratio: missing"):
        m.load_table(bad)
