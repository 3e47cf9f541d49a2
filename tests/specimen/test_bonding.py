"""Bond detection, classing and strength drawing (Table 2)."""

from __future__ import annotations

import numpy as np
import pytest

from mcsflow.materials import load_table
from mcsflow.specimen.bonding import bond_pairs, install_bonds, truncated_normal


def test_contact_and_near_contact_pairs() -> None:
    r = np.array([1.0, 1.0, 1.0, 1.0, 0.5])
    # 0-1 overlap; 1-2 gap 0.04 (< 0.05 * 1); 2-3 gap 0.06 (too far); 3-4 gap 0.02 < 0.025
    x = np.array([0.0, 1.9, 3.94, 6.0, 7.52])
    y = np.zeros(5)
    i, j, gap = bond_pairs(x, y, r, np.full(5, -1), 0.05)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 1), (1, 2), (3, 4)]
    assert gap == pytest.approx([-0.1, 0.04, 0.02])


def test_same_clump_never_bonded_and_classes() -> None:
    r = np.full(3, 1.0)
    x = np.array([0.0, 2.0, 4.0])
    y = np.zeros(3)
    i, j, _ = bond_pairs(x, y, r, np.array([-1, 0, 0]), 0.05)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 1)]
    mat = np.array([0, 1, 1])
    b = install_bonds(x, y, r, mat, np.array([-1, 0, 1]), load_table(), 0.05, 0.1,
                      np.random.default_rng(0))  # fmt: skip
    assert b.bond_class.tolist() == [1, 2]
    assert b.counts() == {"sand_sand": 0, "sand_calcite": 1, "calcite_calcite": 1}


def test_strengths_and_lambda_per_class() -> None:
    rng = np.random.default_rng(1)
    n = 4000
    x = np.arange(n) * 2.0
    r = np.ones(n)
    mat = np.zeros(n, np.int64)
    mat[n // 2 :] = 1
    b = install_bonds(x, np.zeros(n), r, mat, np.full(n, -1), load_table(), 0.05, 0.1, rng)
    ss, cc = b.bond_class == 0, b.bond_class == 2
    assert b.lam[ss].min() >= 0.25 and b.lam[ss].max() <= 0.50
    assert b.lam[ss].std() > 0.05  # uniform, not fixed
    assert np.all(b.lam[cc] == 0.5)
    assert b.rbar == pytest.approx(b.lam * 1.0)
    # Table 2: sand-sand pb_ten 13.5 +- 1.0 MPa, calcite-calcite pb_coh 17.5 +- 1.5 MPa
    assert b.ten[ss].mean() == pytest.approx(13.5e6, rel=0.01)
    assert b.ten[ss].std() == pytest.approx(1.0e6, rel=0.1)
    assert b.coh[cc].mean() == pytest.approx(17.5e6, rel=0.01)


def test_truncated_normal_respects_floor() -> None:
    v = truncated_normal(1.0, 1.0, 0.5, 20000, np.random.default_rng(2))
    assert v.min() >= 0.5
    # mean of N(1, 1) truncated below at 0.5: 1 + phi(-0.5) / (1 - Phi(-0.5)) = 1.5092
    assert v.mean() == pytest.approx(1.5092, abs=0.02)
