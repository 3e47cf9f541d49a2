"""User-facing failures: one-line RunError messages naming what is wrong."""

from __future__ import annotations

import numpy as np
import pytest

from mcsflow.engine import DemState, Simulation
from mcsflow.errors import RunError
from mcsflow.materials import MaterialTable
from tests.engine.helpers import R


def _pair(table: MaterialTable) -> Simulation:
    st = DemState.from_arrays([0.0, 2.0 * R], [0.0, 0.0], [R, R])
    return Simulation(st, table, damping=0.0)


def test_timestep_above_the_stable_bound_is_refused(table: MaterialTable) -> None:
    """A step above √2 × the critical one raises with the key and the values; below is accepted."""
    sim = _pair(table)
    crit = sim.critical_timestep()
    with pytest.raises(RunError, match=r"engine\.timestep: .* above the stable step") as err:
        sim.dt = 1.42 * crit
    assert "\n" not in str(err.value) and f"{crit:.4g}" in str(err.value)
    sim.dt = 1.41 * crit
    assert sim.dt == 1.41 * crit
    st = DemState.from_arrays([0.0, 2.0 * R], [0.0, 0.0], [R, R])
    with pytest.raises(RunError, match="above the stable step"):
        Simulation(st, table, damping=0.0, dt=10.0 * crit)


def test_bonds_lower_the_critical_step(table: MaterialTable) -> None:
    """Bond stiffness counts in the critical step (k̄_n Ā, k̄_n Ī)."""
    sim = _pair(table)
    before = sim.critical_timestep()
    sim.install_bonds([0], [1], [1.0], [1e6], [1e6])
    assert sim.critical_timestep() < before


def test_runaway_names_step_and_disc(table: MaterialTable) -> None:
    """An unstable step (forced past the check) stops with the disc and step named."""
    st = DemState.from_arrays([0.0, 2.0 * R - 1e-5, 10 * R], [0.0, 0.0, 0.0], [R, R, R])
    sim = Simulation(st, table, damping=0.0, vmax=50.0)
    sim._fp[0] = 30.0 * sim.critical_timestep()  # bypass the refusal on purpose
    with pytest.raises(RunError, match=r"engine: disc [01] ran away .* at step \d+") as err:
        sim.run(1000)
    assert "\n" not in str(err.value)
    assert np.isfinite(sim.state.x[2])


def test_bad_bond_input(table: MaterialTable) -> None:
    """install_bonds rejects out-of-range discs, self bonds and non-positive λ̄."""
    sim = _pair(table)
    with pytest.raises(RunError, match="out of range"):
        sim.install_bonds([0], [5], [1.0], [1.0], [1.0])
    with pytest.raises(RunError, match="two different discs"):
        sim.install_bonds([1], [1], [1.0], [1.0], [1.0])
    with pytest.raises(RunError, match="lam"):
        sim.install_bonds([0], [1], [0.0], [1.0], [1.0])
