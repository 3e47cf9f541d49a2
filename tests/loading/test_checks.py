"""Pre-run checks (time step, AE window W_max) and the macro response (σ_p, ε_p, E₅₀)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.config.ae import AEConfig
from mcsflow.config.engine import EngineConfig
from mcsflow.engine import DemState, Simulation
from mcsflow.errors import ConfigError
from mcsflow.loading.checks import check_ae_window, required_window_steps, set_timestep
from mcsflow.loading.response import macro_response
from mcsflow.materials import load_table, poisson_from_kratio, shear_wave_speed


def _pair_sim() -> Simulation:
    st = DemState.from_arrays(
        np.array([0.0, 1.9e-3]), np.array([0.0, 0.0]), np.array([1.0e-3, 0.5e-3]),
        density=2650.0, material=np.array([0, 0]),
    )  # fmt: skip
    sim = Simulation(st, load_table(), damping=0.0, threads=1)
    sim.install_bonds([0], [1], [1.0], [1e6], [1e6])
    return sim


def test_timestep_above_the_stable_bound_is_refused() -> None:
    sim = _pair_sim()
    crit = sim.critical_timestep()
    with pytest.raises(ConfigError, match=r"^engine\.timestep: .* above the stable step"):
        set_timestep(EngineConfig(timestep=1.42 * crit), sim)
    assert set_timestep(EngineConfig(timestep=0.5 * crit), sim) == 0.5 * crit
    assert set_timestep(EngineConfig(safety_factor=0.8), sim) == pytest.approx(0.8 * crit)
    assert set_timestep(EngineConfig(safety_factor=1.4), sim) == pytest.approx(1.4 * crit)
    with pytest.raises(ValueError, match="safety_factor"):
        EngineConfig(safety_factor=1.5)


def test_window_rules_in_steps() -> None:
    sim = _pair_sim()
    sim.dt = 1e-8
    table = load_table()
    assert required_window_steps(AEConfig(window="steps", window_steps=30), sim, table) == 30
    assert required_window_steps(AEConfig(window="time", window_time=1e-6), sim, table) == 100
    row = table[0]
    vs = shear_wave_speed(row.emod, poisson_from_kratio(row.kratio), 2650.0)
    want = math.ceil(2.0 * 1.0e-3 / (0.5 * vs) / 1e-8 * (1 - 1e-9))  # larger source R = 1 mm
    assert required_window_steps(AEConfig(window="shear_wave"), sim, table) == want
    with pytest.raises(ConfigError, match=r"^output\.ae_window_max: "):
        check_ae_window(want - 1, AEConfig(), sim, table)
    assert check_ae_window(want, AEConfig(), sim, table) == want


def test_macro_response_of_a_known_path() -> None:
    e = np.linspace(0.0, 0.006, 601)
    s = np.where(e < 0.002, 1e9 * e, 2e6 + 0.5e9 * (e - 0.002))  # E = 1 GPa up to 2 MPa
    s = np.where(e > 0.004, 3e6 - 2e9 * (e - 0.004), s)  # peak 3 MPa at 4 per mille
    m = macro_response(e, s)
    assert m.peak_stress == pytest.approx(3e6, rel=1e-12)
    assert m.peak_strain == pytest.approx(0.004, abs=1e-12)
    assert m.e50 == pytest.approx(1e9, rel=1e-9)  # 1.5 MPa is on the linear branch
