"""Parallel bonds at contacts and near-contacts, classed by material, strengths per Table 2.

A bond is installed between discs i < j of different bodies (seeds of one crystal are a rigid
clump, never bonded to each other) whose gap d − R_i − R_j is below ``gap_ratio`` · min(R_i, R_j)
(contacts have a negative gap). Class = material_i + material_j: 0 sand-sand, 1 sand-calcite,
2 calcite-calcite (:class:`mcsflow.materials.ContactClass`).

Per bond: λ̄ ~ U(low, high) of the class (Table 2: U(0.25, 0.50) sand-sand, 0.5 otherwise);
pb_ten ~ N(mean, std) and pb_coh ~ N(mean, std) of the class, truncated below
``strength_floor`` × mean (values below the floor are redrawn, i.e. a truncated normal);
R̄ = λ̄ min(R_i, R_j) [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mcsflow.materials import MaterialTable

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

CLASS_KEYS: tuple[str, str, str] = ("sand_sand", "sand_calcite", "calcite_calcite")


@dataclass(frozen=True, slots=True)
class Bonds:
    """Installed bonds, each array of shape (nb,): discs ``i < j``, ``bond_class`` (0-2),
    ``gap`` [m] (negative = overlap), ``lam`` λ̄ [1], ``rbar`` R̄ [m], ``ten`` and ``coh`` [Pa]."""

    i: I64
    j: I64
    bond_class: npt.NDArray[np.int8]
    gap: F64
    lam: F64
    rbar: F64
    ten: F64
    coh: F64

    def counts(self) -> dict[str, int]:
        """Bonds per class name."""
        c = np.bincount(self.bond_class.astype(np.int64), minlength=3)
        return {k: int(c[n]) for n, k in enumerate(CLASS_KEYS)}


def bond_pairs(x: F64, y: F64, r: F64, clump: I64, gap_ratio: float) -> tuple[I64, I64, F64]:
    """Disc pairs (i < j, sorted) with gap < gap_ratio · min(R_i, R_j), not in one clump.

    The engine's pair search (:func:`mcsflow.engine.pairs_within`, cell list, O(n)) with the
    looser cutoff gap < gap_ratio · max(R_i, R_j) ≤ gap_ratio · (R_i + R_j), then the exact
    test. Returns (i, j, gap [m]).
    """
    from mcsflow.engine import pairs_within

    if x.size == 0:
        e = np.zeros(0, np.int64)
        return e, e.copy(), np.zeros(0)
    ii, jj = pairs_within(x, y, r, 0.0, gap_ratio, clump)
    gap = np.hypot(x[jj] - x[ii], y[jj] - y[ii]) - r[ii] - r[jj]
    ok = gap < gap_ratio * np.minimum(r[ii], r[jj])
    return ii[ok], jj[ok], gap[ok]


def truncated_normal(
    mean: float, std: float, floor: float, n: int, rng: np.random.Generator
) -> F64:
    """``n`` draws of N(mean, std) conditioned on value >= floor (redraws below the floor)."""
    out = rng.normal(mean, std, n) if std > 0 else np.full(n, mean)
    bad = out < floor
    while np.any(bad):
        out[bad] = rng.normal(mean, std, int(bad.sum()))
        bad = out < floor
    return out


def install_bonds(
    x: F64,
    y: F64,
    r: F64,
    material: I64,
    clump: I64,
    table: MaterialTable,
    gap_ratio: float,
    strength_floor: float,
    rng: np.random.Generator,
) -> Bonds:
    """Bonds at every contact and near-contact with per-class λ̄ and strengths (Table 2)."""
    i, j, gap = bond_pairs(x, y, r, clump, gap_ratio)
    cls = (material[i] + material[j]).astype(np.int8)
    nb = i.size
    lam = np.empty(nb)
    ten = np.empty(nb)
    coh = np.empty(nb)
    for c, key in enumerate(CLASS_KEYS):
        sel = np.flatnonzero(cls == c)
        prm = table[key]
        lo, hi = prm.radius_multiplier
        lam[sel] = rng.uniform(lo, hi, sel.size) if hi > lo else lo
        ten[sel] = truncated_normal(
            prm.pb_ten_mean, prm.pb_ten_std, strength_floor * prm.pb_ten_mean, sel.size, rng
        )
        coh[sel] = truncated_normal(
            prm.pb_coh_mean, prm.pb_coh_std, strength_floor * prm.pb_coh_mean, sel.size, rng
        )
    rbar = lam * np.minimum(r[i], r[j])
    return Bonds(i=i, j=j, bond_class=cls, gap=gap, lam=lam, rbar=rbar, ten=ten, coh=coh)
