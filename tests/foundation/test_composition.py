"""Composition, eqs 1-6, against the paper's typical conditions."""

from __future__ import annotations

import math

import pytest

from mcsflow.composition import compose, composition_from_config, pore_filling_from_masses
from mcsflow.config.composition import CompositionConfig
from mcsflow.errors import ConfigError


def test_paper_typical_conditions() -> None:
    c = compose(0.405, 0.182)
    # paper-equations.md section 1: 0.1701, 0.0310, 0.9690, 0.1392 (to 4 decimals)
    assert c.n_2d == pytest.approx(0.1701, abs=5e-5)
    assert c.calcite_fraction == pytest.approx(0.0310, abs=5e-5)
    assert c.sand_fraction == pytest.approx(0.9690, abs=5e-5)
    assert c.n_sand == pytest.approx(0.1392, abs=5e-5)


def test_identities() -> None:
    c = compose(0.3, 0.5)
    assert c.n_2d == pytest.approx(0.42 * 0.09 + 0.25 * 0.3, rel=1e-15)
    # the filled pore space plus what is left is the 2-D porosity
    assert c.calcite_fraction + c.n_sand == pytest.approx(c.n_2d, rel=1e-14)
    assert c.sand_fraction + c.calcite_fraction == pytest.approx(1.0, rel=1e-15)
    assert c.solid_fraction == pytest.approx(1.0 - c.n_sand)


def test_pore_filling_from_masses() -> None:
    # 2 cycles of 5.4 g and 4.6 g of CaCO3 (2710 kg/m^3) in 20 cm^3 of pores
    p = pore_filling_from_masses([5.4e-3, 4.6e-3], 2710.0, 20e-6)
    assert p == pytest.approx((10e-3 / 2710.0) / 20e-6, rel=1e-14)
    cfg = CompositionConfig(
        n_lab=0.405, pore_filling=None, calcite_masses=(5.4e-3, 4.6e-3), pore_volume=20e-6
    )
    assert composition_from_config(cfg).pore_filling == pytest.approx(p)


@pytest.mark.parametrize(("n_lab", "p"), [(0.0, 0.2), (1.0, 0.2), (0.4, 0.0), (0.4, 1.0)])
def test_out_of_range(n_lab: float, p: float) -> None:
    with pytest.raises(ConfigError, match=r"composition\.(n_lab|pore_filling)"):
        compose(n_lab, p)


def test_overfilled_masses_rejected() -> None:
    with pytest.raises(ConfigError, match="outside"):
        pore_filling_from_masses([1.0], 2710.0, 1e-6)
    assert math.isfinite(pore_filling_from_masses([0.0, 1e-9], 2710.0, 1e-6))
