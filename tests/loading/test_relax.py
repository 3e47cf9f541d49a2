"""The relaxation before loading (:meth:`UniaxialTest.prepare`): ``loading.relax_damping``
settles a ringing specimen, and the engine's damping is back for the loading."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.config.loading import LoadingConfig
from mcsflow.engine import Simulation
from mcsflow.loading.uniaxial import UniaxialTest
from mcsflow.materials import load_table
from tests.loading.test_lattice import RHO, R, _lattice

LOW = 0.01  # about the AE damping of the studies (Q_s = 100: alpha = 0.0157)


def _ringing() -> Simulation:
    """The bonded lattice between its platens, low damping, the top platen pushed in for 400
    steps at 0.5 m/s and stopped: the lattice rings."""
    sim, _ = _lattice(load_table())
    sim.damping = LOW
    sim.set_wall_velocity(1, 0.0, -0.5)
    sim.run(400)
    sim.set_wall_velocity(1, 0.0, 0.0)
    return sim


def _lattice_ke(sim: Simulation) -> float:
    """Kinetic energy [J/m] without the loose disc, which flies on untouched at 2 m/s."""
    loose = 0.5 * RHO * math.pi * R**2 * 2.0**2
    return sim.kinetic_energy() - loose


def _ringing_left(sim: Simulation) -> float:
    """The largest lattice kinetic energy over the next 600 steps (sampled every 20): the
    amplitude of what still rings, whatever its phase. Runs ``sim`` on."""
    peak = 0.0
    for _ in range(30):
        sim.run(20)
        peak = max(peak, _lattice_ke(sim))
    return peak


def _relaxed(relax_damping: float | None) -> Simulation:
    sim = _ringing()
    cfg = LoadingConfig(platen_speed=0.0025, relax_steps=300, relax_damping=relax_damping)
    UniaxialTest(sim, cfg, bottom=0, top=1).prepare()
    return sim


def test_relax_damping_settles_the_ringing_and_is_undone() -> None:
    low = _relaxed(None)
    high = _relaxed(0.7)
    assert low.damping == high.damping == LOW  # the loading runs with the engine's damping
    # an explicit relax_damping equal to the engine's is the default, to the bit
    same = _relaxed(LOW)
    a, b = low.get_state(), same.get_state()
    for key in ("state.x", "state.y", "state.vx", "state.vy", "state.omega", "engine.fp"):
        np.testing.assert_array_equal(a[key], b[key])
    # what still rings after 300 relaxation steps: with the engine's low damping most of it, with
    # 0.7 next to nothing
    ke0 = _ringing_left(_ringing())
    assert ke0 > 1e-3 * 0.5 * RHO * math.pi * R**2  # it rings (a mean speed ≳ 0.03 m/s)
    left_low, left_high = _ringing_left(low), _ringing_left(high)
    assert left_low > 0.5 * ke0  # measured 0.70
    assert left_high < 1e-6 * left_low  # measured 1e-14


def test_relax_damping_bounds() -> None:
    with pytest.raises(ValueError, match="relax_damping"):
        LoadingConfig(relax_damping=1.0)
    with pytest.raises(ValueError, match="relax_damping"):
        LoadingConfig(relax_damping=-0.1)
    sim = _ringing()
    with pytest.raises(Exception, match="damping"):
        sim.damping = 1.5
