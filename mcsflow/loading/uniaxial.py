"""The uniaxial compression test of section 4 of the paper, on an engine :class:`Simulation`.

Protocol: the vessel's side walls are removed, the specimen relaxes for ``relax_steps`` (or
``relax_time``; with local damping ``relax_damping``, default the engine's), then the
top and bottom platens (walls) move toward each other at ``platen_speed`` each; the sides are free.
The platens start from rest and reach full speed along a half-cosine ramp,
v(t) = v (1 − cos(π t / t_r)) / 2 for t < t_r, with t_r = ``platen_ramp_strain`` · g0 / (2 v): a
sudden start sends a stress wave that rings to the peak (about ±0.05 MPa, period ≈ 1e-4 in
strain, at scale 1), a ramp over several of its periods does not excite it. The velocity is held
on intervals of 50 steps from the start of loading at the ramp's value at each interval's
midpoint (:meth:`UniaxialTest.advance`): the ramp is a function of the step alone, so neither
the history cadence nor a resume changes the motion.

Probes (per unit thickness t):
- axial stress σ = ½ (|F_top,y| + |F_bottom,y|) / (w t) [Pa], compression positive, with w the
  current specimen width from the disc extremes (max(x + R) − min(x − R)) over the discs that
  belong to the specimen body (:func:`specimen_width`);
- axial strain ε = (g0 − g) / g0 [1], g the platen gap, g0 its value when loading starts;
- lateral strain ε_l = (w − w0) / w0 [1], expansion positive.

Default speed: 0.05 m/s per platen, the value of the PFC studies of 50 × 100 mm specimens (strain
rate 2 v / H = 1 /s at full scale, 10 /s at ``--scale 0.1``). The test is quasi-static when the
loading time to the peak, t_p = ε_p H / (2 v), is long against the time a P wave needs to cross the
specimen, H / V_p: their ratio ε_p V_p / (2 v) does not depend on the specimen size and is about
0.0035 × 2 km/s / 0.1 m/s ≈ 70 crossings at the default speed.
``tests/run/test_quasi_static.py`` (slow) measures how much halving the speed moves σ_p, E₅₀
and ε_p.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mcsflow.config.loading import LoadingConfig
from mcsflow.engine import Simulation


@dataclass(frozen=True, slots=True)
class Probe:
    """One sample of the test: the ``history`` row (units as in the variable registry)."""

    step: int
    time: float
    strain: float
    stress: float
    lateral_strain: float
    wall_top: float
    wall_bottom: float
    cracks_tensile: int
    cracks_shear: int
    kinetic_energy: float
    strain_energy: float

    def row(self) -> dict[str, np.ndarray]:
        """The probe as a one-row ``history`` append (exact registry dtypes)."""
        ints = {"step", "cracks_tensile", "cracks_shear"}
        return {
            k: np.array([getattr(self, k)], dtype=np.int64 if k in ints else np.float64)
            for k in self.__slots__  # type: ignore[attr-defined]
        }


def specimen_body(sim: Simulation) -> np.ndarray:
    """Mask (n,) of the discs that belong to the specimen body: touching or bonded to something
    (a disc or a platen), and every member of a crystal that has such a member.

    With free sides and no gravity a disc knocked loose keeps flying; counted in the extremes it
    would inflate the width (and deflate the stress) without bound.
    """
    s = sim.state
    body = sim.in_contact(walls=True)
    members = s.clump >= 0
    if np.any(members):
        nc = int(s.clump_mass.shape[0])
        hit = np.bincount(s.clump[members], weights=body[members], minlength=nc) > 0
        body[members] = hit[s.clump[members]]
    return body


def specimen_width(sim: Simulation) -> float:
    """Width of the specimen from the disc extremes, max(x + R) − min(x − R) [m], over the
    discs of :func:`specimen_body` (all discs if none touches anything)."""
    s = sim.state
    body = specimen_body(sim)
    if not np.any(body):
        body = np.ones(s.n_discs, dtype=bool)
    x, r = s.x[body], s.radius[body]
    return float(np.max(x + r) - np.min(x - r))


class UniaxialTest:
    """Platen-driven compression of a specimen whose vessel walls are ``bottom, top, sides``.

    Parameters
    ----------
    sim: the simulation holding the specimen and its vessel walls.
    cfg: the ``[loading]`` section.
    bottom, top: wall ids of the platens (horizontal segments).
    sides: wall ids removed before loading.
    """

    RAMP_INTERVAL = 50  # steps: the ramp's speed is held on intervals of this length

    def __init__(
        self,
        sim: Simulation,
        cfg: LoadingConfig,
        *,
        bottom: int,
        top: int,
        sides: tuple[int, ...] = (),
    ) -> None:
        self.sim = sim
        self.cfg = cfg
        self.bottom = bottom
        self.top = top
        self.sides = sides
        self.gap0 = 0.0
        self.width0 = 0.0
        self.step0 = -1  # step at which loading started (-1: not started)
        self.ramp_steps = 0  # t_r / dt [steps]; 0: full speed at once

    # ------------------------------------------------------------------ state
    def _gap(self) -> float:
        pos = self.sim.wall_positions()
        return float(pos[self.top, 1] - pos[self.bottom, 1])

    @property
    def relax_steps(self) -> int:
        """Steps of the relaxation at the simulation's Δt (``relax_steps`` or ``relax_time``)."""
        return self.cfg.relaxation_steps(self.sim.dt)

    def prepare(self) -> None:
        """Remove the side walls, relax, record the reference gap and width, start the platens."""
        sim = self.sim
        if self.sides:
            sim.remove_walls(list(self.sides))
        for w in (self.bottom, self.top):
            sim.set_wall_velocity(w, 0.0, 0.0)
        relax = self.relax_steps
        if relax:
            alpha = sim.damping
            if self.cfg.relax_damping is not None:
                sim.damping = self.cfg.relax_damping
            try:
                sim.run(relax)
            finally:
                sim.damping = alpha
        self.gap0 = self._gap()
        self.width0 = specimen_width(sim)
        self.step0 = sim.step
        t_ramp = self.cfg.platen_ramp_strain * self.gap0 / (2.0 * self.cfg.platen_speed)
        self.ramp_steps = math.ceil(t_ramp / sim.dt) if t_ramp > 0 else 0
        self._set_speed(self.speed_at(sim.step))  # at rest, or full speed without a ramp

    def speed_at(self, step: float) -> float:
        """Platen speed [m/s] of the ramp at ``step`` (a real number of steps)."""
        v = self.cfg.platen_speed
        if self.step0 < 0:
            return 0.0
        if self.ramp_steps <= 0:
            return v
        u = (step - self.step0) / self.ramp_steps
        if u >= 1.0:
            return v
        return 0.5 * v * (1.0 - math.cos(math.pi * max(u, 0.0)))

    def _set_speed(self, v: float) -> None:
        self.sim.set_wall_velocity(self.bottom, 0.0, v)
        self.sim.set_wall_velocity(self.top, 0.0, -v)

    def advance(self, n: int) -> None:
        """Run ``n`` steps with the platens driven by the ramp (bottom up, top down).

        During the ramp the speed is held on intervals of :attr:`RAMP_INTERVAL` steps counted
        from the start of loading, at the ramp's value at each interval's midpoint, so the
        motion depends on the step alone, not on how the run is cut into blocks (history
        samples, checkpoints, a resume)."""
        sim = self.sim
        end = sim.step + n
        while sim.step < end:
            k = sim.step - self.step0
            if self.step0 < 0 or self.ramp_steps <= 0 or k >= self.ramp_steps:
                self._set_speed(self.speed_at(sim.step))
                sim.run(end - sim.step)
                return
            q = self.RAMP_INTERVAL
            lo = (k // q) * q
            m = min(end - sim.step, self.step0 + lo + q - sim.step)
            self._set_speed(self.speed_at(self.step0 + lo + 0.5 * q))
            sim.run(m)

    def state(self) -> dict[str, float]:
        """Reference values to checkpoint (restored by :meth:`restore`)."""
        return {
            "gap0": self.gap0,
            "width0": self.width0,
            "step0": self.step0,
            "ramp_steps": self.ramp_steps,
        }

    def restore(self, values: dict[str, float]) -> None:
        """Restore the reference gap, width and ramp after a resume (the velocities are engine
        state; a checkpoint without a ramp resumes at full speed, as it was written)."""
        self.gap0 = float(values["gap0"])
        self.width0 = float(values["width0"])
        self.step0 = int(values.get("step0", -1))
        self.ramp_steps = int(values.get("ramp_steps", 0))
        if self.step0 < 0:  # written before ramps existed: the platens already run at full speed
            self.step0 = 0

    # ------------------------------------------------------------------ probes
    def probe(self, *, energies: bool = True) -> Probe:
        """Sample stress, strains, platen positions, crack counts and energies now."""
        sim = self.sim
        pos = sim.wall_positions()
        f = sim.wall_forces()
        width = specimen_width(sim)
        force = 0.5 * (abs(f[self.top, 1]) + abs(f[self.bottom, 1]))
        thickness = 1.0
        gap = float(pos[self.top, 1] - pos[self.bottom, 1])
        nt, ns = sim.crack_counts()
        return Probe(
            step=sim.step,
            time=sim.time,
            strain=(self.gap0 - gap) / self.gap0 if self.gap0 > 0 else 0.0,
            stress=force / (width * thickness),
            lateral_strain=(width - self.width0) / self.width0 if self.width0 > 0 else 0.0,
            wall_top=float(pos[self.top, 1]),
            wall_bottom=float(pos[self.bottom, 1]),
            cracks_tensile=nt,
            cracks_shear=ns,
            kinetic_energy=sim.kinetic_energy() if energies else float("nan"),
            strain_energy=sim.strain_energy() if energies else float("nan"),
        )
