"""Checks a run must pass before its store is created: time step and AE tap window.

- time step: a fixed ``engine.timestep`` must not exceed the critical step of the bonded
  specimen (its bonds stiffen the discs, so it is checked after they are installed);
- W_max: the AE taps are recorded for ``output.ae_window_max`` steps after each crack; the
  longest crack window the analysis will ask for (``[ae]`` rule, pfc-lpbm-and-ae.md §2) must fit:
  ``steps``: ``window_steps``; ``time``: ceil(``window_time`` / Δt); ``shear_wave``: the largest
  t_d = 2 R_max / (0.5 V_s) (eq 16) over the installed bonds, in steps (R_max the larger source
  radius, a crystal member counting with its crystal's equivalent radius; V_s of the slower
  source material), converted as :func:`mcsflow.ae.windows.crack_durations` does.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from mcsflow.config.ae import AEConfig
from mcsflow.config.engine import EngineConfig
from mcsflow.engine import Simulation
from mcsflow.errors import ConfigError, RunError
from mcsflow.materials import Material, MaterialTable, poisson_from_kratio, shear_wave_speed

F64 = npt.NDArray[np.float64]

#: Table-2 class whose E* and κ* set the shear-wave speed of each material (eq 16).
_WAVE_CLASS = {int(Material.SAND): 0, int(Material.CALCITE): 2}


def set_timestep(eng: EngineConfig, sim: Simulation) -> float:
    """Set Δt [s] of ``sim``: ``engine.timestep`` if given, else ``safety_factor`` × the
    critical step. Returns Δt.

    The bound is the engine's (``Simulation.dt`` refuses a step above √2 × the critical step,
    the guaranteed-stable bound); a fixed ``engine.timestep`` above it is a :class:`ConfigError`
    that says what to change.
    """
    if eng.timestep is None:
        sim.dt = eng.safety_factor * sim.critical_timestep()
        return sim.dt
    try:
        sim.dt = eng.timestep
    except RunError as err:
        raise ConfigError(
            f"{err}; lower it or leave it unset (default {eng.safety_factor} x critical)"
        ) from None
    return sim.dt


def source_radii(sim: Simulation) -> F64:
    """Radius each disc counts with as an AE source (n,) [m]: its own, or for a crystal member
    the crystal's equivalent radius √(m_clump / (ρ π)) (as the engine's ``cracks.radius_*``)."""
    s = sim.state
    r = s.radius.astype(np.float64).copy()
    m = s.clump >= 0
    if np.any(m):
        r[m] = np.sqrt(s.clump_mass[s.clump[m]] / (s.density[m] * math.pi))
    return r


def wave_speeds(sim: Simulation, table: MaterialTable) -> F64:
    """Shear-wave speed V_s of each disc's material (n,) [m/s] (eq 16, Table 2 E* and κ*)."""
    s = sim.state
    out = np.empty(s.n_discs)
    for mat, cls in _WAVE_CLASS.items():
        sel = s.material == mat
        if np.any(sel):
            row = table[cls]
            nu = poisson_from_kratio(row.kratio)
            out[sel] = [shear_wave_speed(row.emod, nu, float(rho)) for rho in s.density[sel]]
    return out


def bond_source_radii(sim: Simulation) -> F64:
    """R_max of each installed bond's crack (n_bonds,) [m]: the larger source radius of its
    two discs (:func:`source_radii`), as the analysis takes it from ``cracks.radius_*``."""
    r = source_radii(sim)
    s = sim.state
    return np.maximum(r[s.bond_i], r[s.bond_j])


def bond_window_steps(ae: AEConfig, sim: Simulation, table: MaterialTable) -> npt.NDArray[np.int64]:
    """The crack window d [steps] the ``[ae]`` rule gives each installed bond (n_bonds,):
    ``steps``: ``window_steps``; ``time``: ceil(``window_time`` / Δt); ``shear_wave``:
    ceil(2 R_max / (0.5 V_s) / Δt), R_max from :func:`bond_source_radii`, V_s of the slower
    source material (as :func:`mcsflow.ae.windows.crack_durations` computes it per crack)."""
    s = sim.state
    nb = s.n_bonds
    if ae.window == "steps":
        return np.full(nb, int(ae.window_steps), dtype=np.int64)
    dt = sim.dt
    if ae.window == "time":
        return np.full(nb, math.ceil(ae.window_time / dt * (1.0 - 1e-9)), dtype=np.int64)
    if nb == 0:
        return np.zeros(0, dtype=np.int64)
    vs = wave_speeds(sim, table)
    td = 2.0 * bond_source_radii(sim) / (0.5 * np.minimum(vs[s.bond_i], vs[s.bond_j]))
    return np.ceil(td / dt * (1.0 - 1e-9)).astype(np.int64)


def required_window_steps(ae: AEConfig, sim: Simulation, table: MaterialTable) -> int:
    """The longest crack window [steps] the ``[ae]`` rule can ask for on this specimen."""
    if ae.window == "steps":
        return int(ae.window_steps)
    if ae.window == "time":
        return math.ceil(ae.window_time / sim.dt * (1.0 - 1e-9))
    d = bond_window_steps(ae, sim, table)
    return int(d.max()) if d.size else 0


def check_ae_window(window_max: int, ae: AEConfig, sim: Simulation, table: MaterialTable) -> int:
    """Refuse a W_max shorter than the AE window rule needs; returns the need [steps]."""
    need = required_window_steps(ae, sim, table)
    if window_max < need:
        raise ConfigError(
            f"output.ae_window_max: {window_max} steps is shorter than the AE window rule needs "
            f"({need} steps for ae.window = {ae.window!r} at dt = {sim.dt:.4g} s); raise it to "
            f"at least {need}"
        )
    return need
