"""The platen ramp of :class:`mcsflow.loading.uniaxial.UniaxialTest`: travel, shape, resume."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from mcsflow.config.loading import LoadingConfig
from mcsflow.loading.uniaxial import UniaxialTest
from mcsflow.materials import load_table
from tests.loading.test_lattice import _lattice

SPEED = 0.0025  # m/s per platen
RAMP = 2.0e-4  # platen_ramp_strain [1]


def _loaded(ramp: float = RAMP) -> UniaxialTest:
    sim, _ = _lattice(load_table())
    cfg = LoadingConfig(platen_speed=SPEED, platen_ramp_strain=ramp, relax_steps=0)
    test = UniaxialTest(sim, cfg, bottom=0, top=1)
    test.prepare()
    return test


def test_ramp_travel_is_half_the_full_speed_travel() -> None:
    """Over the ramp t_r = ε_r g0 / (2v) the half-cosine speed v (1 − cos(π t/t_r))/2 averages
    v/2, so the platens close the gap by half of what full speed would: ε = ε_r / 2 at its end
    (held on 50-step intervals at their midpoint speed: a composite midpoint rule, whose leading
    error term, ∝ ∫f″ = f′(t_r) − f′(0), vanishes for the half-cosine), then the full speed."""
    test = _loaded()
    sim = test.sim
    dt, g0 = sim.dt, test.gap0
    assert test.ramp_steps == math.ceil(RAMP * g0 / (2.0 * SPEED) / dt)
    assert test.ramp_steps > 10 * 50  # the ramp spans many blocks (869 steps here)
    test.advance(test.ramp_steps)
    travel = test.ramp_steps * dt * SPEED  # full-speed travel of one platen over the ramp [m]
    strain = (g0 - test._gap()) / g0
    assert strain == pytest.approx(travel / g0, rel=1e-3)  # = ε_r / 2 up to the ceil
    assert strain == pytest.approx(RAMP / 2.0, rel=2e-3)
    # after the ramp: exactly full speed
    assert test.speed_at(sim.step) == SPEED
    s0 = test._gap()
    test.advance(200)
    assert (s0 - test._gap()) == pytest.approx(2.0 * SPEED * 200 * dt, rel=1e-9)


def test_ramp_shape() -> None:
    """Zero speed and zero acceleration at the start, half speed halfway, monotone to v."""
    test = _loaded()
    r, s0 = test.ramp_steps, test.step0
    assert test.speed_at(s0) == 0.0
    assert test.speed_at(s0 + 0.5 * r) == pytest.approx(0.5 * SPEED, rel=1e-12)
    assert test.speed_at(s0 + r) == SPEED
    assert test.speed_at(s0 + 0.01 * r) < 1e-3 * SPEED  # (π·0.01)²/4 = 2.5e-4 of v
    speeds = [test.speed_at(s0 + k * r / 100) for k in range(101)]
    assert all(b >= a for a, b in itertools.pairwise(speeds))


def test_no_ramp_is_full_speed_at_once() -> None:
    test = _loaded(ramp=0.0)
    assert test.ramp_steps == 0
    assert test.speed_at(test.step0) == SPEED
    assert test.sim.state.wall_vy[0] == SPEED and test.sim.state.wall_vy[1] == -SPEED


def test_ramp_survives_a_checkpoint() -> None:
    """The ramp is a function of the step: restored from ``state()`` it gives the same speeds;
    a checkpoint written without one (full speed already) resumes at full speed."""
    test = _loaded()
    saved = test.state()
    other = UniaxialTest(test.sim, test.cfg, bottom=0, top=1)
    other.restore(saved)
    for k in (0, 17, test.ramp_steps // 3, test.ramp_steps, 5 * test.ramp_steps):
        assert other.speed_at(test.step0 + k) == test.speed_at(test.step0 + k)
    legacy = UniaxialTest(test.sim, test.cfg, bottom=0, top=1)
    legacy.restore({"gap0": saved["gap0"], "width0": saved["width0"]})
    assert legacy.speed_at(test.step0) == SPEED


def test_ramp_does_not_depend_on_how_the_run_is_cut() -> None:
    """The same steps in blocks of 37 or in one call: the same platen positions, bit for bit."""
    a, b = _loaded(), _loaded()
    for _ in range(30):
        a.advance(37)
    b.advance(30 * 37)
    assert a.sim.step == b.sim.step
    assert a._gap() == b._gap()
    assert np.array_equal(a.sim.state.x, b.sim.state.x)
