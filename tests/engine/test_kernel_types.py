"""One compiled copy of each kernel: a model without bonds (genesis) and a bonded one give the
kernels the same numba types, so a fresh clone compiles the step loop once, not once per kind of
model (the bondless copy cost the first ``mcsflow run`` about 75 s of compilation)."""

from __future__ import annotations

import numba
import numpy as np

from mcsflow.engine import DemState, Simulation
from mcsflow.engine.kernels import measures
from mcsflow.materials import MaterialTable
from tests.engine.helpers import R, bonded_specimen, lattice


def _bare(table: MaterialTable) -> Simulation:
    x, y, r = lattice(6, 6, 2.0 * R, np.random.default_rng(3))
    return Simulation(DemState.from_arrays(x, y, r, density=2650.0), table, damping=0.0157)


def test_bundles_have_one_type_with_and_without_bonds(table: MaterialTable) -> None:
    bare = _bare(table)
    bonded = bonded_specimen(table, nx=6, ny=6)
    assert bare.state.n_bonds == 0 and bonded.state.n_bonds > 0
    for a, b in zip(bare._bundles(), bonded._bundles(), strict=True):
        assert numba.typeof(a) == numba.typeof(b), type(a).__name__


def test_strain_energy_compiles_once_for_both_kinds(table: MaterialTable) -> None:
    bare = _bare(table)
    bonded = bonded_specimen(table, nx=6, ny=6)
    bonded.run(20)
    assert bare.strain_energy() == 0.0
    assert bonded.strain_energy() > 0.0
    assert len(measures.strain_energy.signatures) == 1
