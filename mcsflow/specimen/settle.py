"""Final relaxation of the packed vessel with friction, on the engine (genesis stage 4).

The frictionless stages 1-3 (:mod:`mcsflow.specimen.packing`) compact the packing to the servo
stress, but a frictionless packing at σ0 = 0.05 MPa has no static equilibrium near that state: it
keeps creeping (docs/specimen.md, "Known limits"). This stage hands the packed discs and crystals
to the bonded-DEM engine (:class:`mcsflow.engine.Simulation`; no bonds yet) with contact friction
on every disc-disc contact (Table 2's μ per class, or one genesis value; tangential springs with
history), the disc rotations held fixed (PFC ``ball fix spin``; crystals still rotate) and the four
vessel walls servo-controlled to σ0, and cycles until

- KE / strain energy < ``ke_ratio``,
- mean unbalanced force / mean contact force < ``unbalanced_ratio`` and
- both mean wall stresses within ``stress_tolerance`` · σ0 of σ0

(checked every ``check_every`` steps), or ``max_steps``.

**Servo.** Every ``servo_every`` steps each pair of opposite walls moves at
v = e · ε̄ · (L/2) / (``servo_steps`` · Δt) inward, e = (σ0 − σ̃)/σ0 clipped to ±1 (σ̃ the mean
stress of the pair low-passed over the servo updates, σ̃ += ``servo_filter`` (σ − σ̃): at scale 1
the instantaneous wall stress flips the servo's sign every update and the chatter grows until the
top and bottom walls lift off, 39 → 4 kPa in 200 steps; L the box side across them, ε̄ the mean
relative overlap (R1 + R2 − d)/(R1 + R2) of the disc contacts, refreshed at every check). The
stress of a packing near jamming is about proportional to ε̄, so an affine box strain e ε̄ would
remove the error; the servo applies it over
``servo_steps`` steps (1,000 by default, several wave crossings), so the wall moves
quasi-statically. (A servo gain from the wall springs alone, PFC's
G = α A/(k_n N_c Δt), is ~250× too slow here: the packing is much softer than its wall contacts.)
Frictional sliding with fixed spin dilates, so with the walls held still the stress rises instead:
scale 1, 55 → 250 kPa in 9,400 steps. Why the spin is fixed (measured, scale
0.3, μ = 1, α = 0.7): with free rotations the frictional packing still creeps by rolling — at fixed
walls the wall stress falls 53 → 44 kPa in 10,000 steps, the share of sand discs with < 3 contacts
grows 25 → 36 %, and the KE ratio stays at 4e-4; with the spin fixed the same state converges in
1,600 steps with the stress held (49–59 kPa). Fixed spin is infinite rolling resistance: a
packing-only device, the run releases it (the specimen store keeps positions, not velocities).

Quasi-static genesis does not depend on inertia, so the free discs get the mass of a disc of the
median radius where they are lighter (density scaling, as in stages 1-3; the engine step is
``safety`` × its critical step for those masses). Local damping ``damping`` on every degree of
freedom. Free discs without any contact (rattlers in their cages) have their velocities zeroed at
every check: local damping acts on the unbalanced force only and cannot slow a force-free disc.

``servo=False`` holds the walls still instead (PFC: servo off, cycle to equilibrium); the stress
criterion is then not applied.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from mcsflow.materials import MaterialTable

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]


# fields alike in shape to packing.py's PackingParams: another stage's numbers and defaults
@dataclass(frozen=True, slots=True)
class SettleParams:
    """Numbers of the frictional relaxation (SI)."""

    friction: float | None = None
    damping: float = 0.7
    ke_ratio: float = 1.0e-4
    unbalanced_ratio: float = 1.0e-2
    max_steps: int = 4_000
    check_every: int = 200
    safety: float = 0.8
    threads: int = 0
    fix_spin: bool = True
    servo: bool = True
    stress: float = 5.0e4
    stress_tolerance: float = 0.5
    servo_steps: int = 1000
    servo_every: int = 10
    servo_relief: float = 1.0
    servo_filter: float = 0.1


@dataclass(slots=True)
class SettleResult:
    """The settled state: disc positions, clump poses (rotation since the hand-off), contacts."""

    x: F64
    y: F64
    radius: F64
    walls: F64
    clump_x: F64
    clump_y: F64
    clump_rotation: F64
    contacts: I64
    stats: dict[str, Any] = field(default_factory=dict)


LOCKED_INERTIA = 1.0e30
"""Polar inertia [kg m²] given to discs whose spin is fixed: the largest torque of a genesis packing
(~1e-6 N m per m) turns such a disc by < 1e-40 rad per step, and their kinetic energy stays 0."""


def genesis_table(table: MaterialTable, friction: float | None) -> MaterialTable:
    """``table`` with friction ``friction`` on the three disc-disc classes (walls unchanged);
    ``None`` keeps Table 2's values."""
    if friction is None:
        return table
    rows = tuple(replace(c, friction=friction) if k < 3 else c for k, c in enumerate(table.classes))
    return MaterialTable(rows)  # type: ignore[arg-type]


def scaled_density(radius: F64, density: F64, free: npt.NDArray[np.bool_]) -> F64:
    """Per-disc density [kg/m³] giving free discs at least the mass of the median free disc."""
    if not np.any(free):
        return density.copy()
    r_med = float(np.median(radius[free]))
    factor = np.where(free, np.maximum(1.0, (r_med / radius) ** 2), 1.0)
    return density * factor


def add_vessel_walls(st: Any, xl: float, xr: float, yb: float, yt: float) -> None:
    """The four vessel walls (ids 0-3: left, right, bottom, top) of the box [xl, xr] × [yb, yt]
    [m] on a :class:`~mcsflow.engine.DemState`. The segments overshoot the corners by 10 % of
    the shorter side (no leak at a corner) and run clockwise, so the discs lie to the right of
    each (the engine servo's default normal)."""
    ext = 0.1 * min(xr - xl, yt - yb)
    st.add_wall(xl, yb - ext, xl, yt + ext)
    st.add_wall(xr, yt + ext, xr, yb - ext)
    st.add_wall(xr + ext, yb, xl - ext, yb)
    st.add_wall(xl - ext, yt, xr + ext, yt)


def vessel_box(sim: Any) -> tuple[float, float, float, float]:
    """(x_left, x_right, y_bottom, y_top) [m] of the four vessel walls (ids 0-3)."""
    pos = sim.wall_positions()
    return float(pos[0, 0]), float(pos[1, 0]), float(pos[2, 1]), float(pos[3, 1])


def pair_stresses(sim: Any) -> tuple[float, float]:
    """Mean normal stress [Pa] of the left/right and of the bottom/top walls (compression +)."""
    xl, xr, yb, yt = vessel_box(sim)
    s = sim.wall_stress(np.array([yt - yb, yt - yb, xr - xl, xr - xl]))
    return float(0.5 * (s[0] + s[1])), float(0.5 * (s[2] + s[3]))


def mean_overlap(sim: Any, c: dict[str, np.ndarray] | None = None) -> float:
    """Mean relative overlap (R1 + R2 − d)/(R1 + R2) of the touching disc-disc contacts [1];
    ``c``: the ``sim.contacts()`` of this step, if already at hand."""
    st = sim.state
    c = sim.contacts() if c is None else c
    disc = c["j"] >= 0
    i, j = c["i"][disc], c["j"][disc]
    rr = st.radius[i] + st.radius[j]
    ov = (rr - np.hypot(st.x[j] - st.x[i], st.y[j] - st.y[i])) / rr
    ov = ov[ov > 0]
    return float(np.mean(ov)) if ov.size else 0.0


def contact_pressure(sim: Any, c: dict[str, np.ndarray] | None = None) -> float:
    """Mean pressure of the disc-disc contact forces in the box [Pa]: p = Σ f·l / (2 A t),
    l the branch vector between the centres (Love-Weber average stress, isotropic part).

    Equal to the wall stress in a packing at rest; at scale 1 the frictionless hand-off holds
    362 kPa inside (553 kPa in the central quarter) against 55 kPa at the walls (docs/specimen.md).
    ``c``: the ``sim.contacts()`` of this step, if already at hand.
    """
    st = sim.state
    c = sim.contacts() if c is None else c
    disc = c["j"] >= 0
    i, j = c["i"][disc], c["j"][disc]
    work = c["fx"][disc] * (st.x[i] - st.x[j]) + c["fy"][disc] * (st.y[i] - st.y[j])
    xl, xr, yb, yt = vessel_box(sim)
    return float(np.sum(work) / (2.0 * (xr - xl) * (yt - yb)))


def _measure(sim: Any, c: dict[str, np.ndarray]) -> dict[str, float]:
    se = sim.strain_energy()
    sx, sy = pair_stresses(sim)
    return {
        "ke_ratio": sim.kinetic_energy() / se if se > 0 else math.inf,
        "unbalanced_ratio": float(sim.unbalanced_force_ratio()),
        "stress_x": sx,
        "stress_y": sy,
        "contact_pressure": contact_pressure(sim, c),
    }


def _servo(sim: Any, params: SettleParams, eps: float, filt: F64) -> None:
    """Set the wall velocities of the stress servo (see the module docstring); ``filt`` (2,) the
    low-passed pair stresses [Pa], updated in place."""
    xl, xr, yb, yt = vessel_box(sim)
    filt += params.servo_filter * (np.array(pair_stresses(sim)) - filt)
    sx, sy = float(filt[0]), float(filt[1])
    s0 = params.stress
    ex = min(max((s0 - sx) / s0, -params.servo_relief), 1.0)
    ey = min(max((s0 - sy) / s0, -params.servo_relief), 1.0)
    rate = eps / (params.servo_steps * sim.dt)
    vx, vy = ex * rate * 0.5 * (xr - xl), ey * rate * 0.5 * (yt - yb)
    sim.set_wall_velocity(0, vx, 0.0)
    sim.set_wall_velocity(1, -vx, 0.0)
    sim.set_wall_velocity(2, 0.0, vy)
    sim.set_wall_velocity(3, 0.0, -vy)


def _done(m: dict[str, float], params: SettleParams) -> bool:
    ok = m["ke_ratio"] < params.ke_ratio and m["unbalanced_ratio"] < params.unbalanced_ratio
    if params.servo:
        tol = params.stress_tolerance * params.stress
        ok = ok and abs(m["stress_x"] - params.stress) <= tol
        ok = ok and abs(m["stress_y"] - params.stress) <= tol
    return ok


def settle(
    x: F64,
    y: F64,
    radius: F64,
    material: I64,
    clump: I64,
    density: F64,
    walls: F64,
    table: MaterialTable,
    params: SettleParams,
) -> SettleResult:
    """Relax the packing with friction and the wall servo until the limits hold.

    Shapes (n,) for the discs (``clump`` −1 for free discs, crystal id otherwise; ``density``
    [kg/m³] the real one); ``walls`` = (x_left, x_right, y_bottom, y_top) [m]. Returns the new
    positions and walls and the crystals' centres and rotations [rad] (since the hand-off).
    """
    from mcsflow.engine import DemState, Simulation

    t0 = time.perf_counter()
    free = clump < 0
    st = DemState.from_arrays(
        x, y, radius, scaled_density(radius, density, free), material.astype(np.int64), clump
    )
    if params.fix_spin:
        st.inertia[free] = LOCKED_INERTIA
    add_vessel_walls(st, *(float(v) for v in walls))
    r_med = float(np.median(radius[free])) if np.any(free) else float(np.median(radius))
    sim = Simulation(
        st,
        genesis_table(table, params.friction),
        damping=params.damping,
        safety=params.safety,
        threads=params.threads,
        taps=False,
        skin=0.5 * r_med,
    )
    c = sim.contacts()
    start = _measure(sim, c)
    eps = mean_overlap(sim, c)
    filt = np.array([start["stress_x"], start["stress_y"]])
    used = 0
    m = start
    history: list[list[float]] = []
    every = max(1, params.servo_every)
    while used < params.max_steps:
        chunk = min(params.check_every, params.max_steps - used)
        done = 0
        while done < chunk:
            k = min(every, chunk - done)
            if params.servo:
                _servo(sim, params, eps, filt)
            sim.run(k)
            done += k
        used += chunk
        idle = free & (sim.contact_counts() == 0)
        st.vx[idle] = 0.0
        st.vy[idle] = 0.0
        st.omega[idle] = 0.0
        c = sim.contacts()
        m = _measure(sim, c)
        eps = mean_overlap(sim, c)
        history.append(
            [float(used), m["ke_ratio"], m["unbalanced_ratio"], m["stress_x"], m["stress_y"]]
        )
        if _done(m, params):
            break
    for w in range(4):
        sim.set_wall_velocity(w, 0.0, 0.0)
    contacts = sim.contact_counts()
    stats = {
        "friction": "table" if params.friction is None else params.friction,
        "fix_spin": params.fix_spin,
        "servo": params.servo,
        "damping": params.damping,
        "timestep": sim.dt,
        "steps": used,
        "rebuilds": sim.n_rebuilds,
        "start": start,
        "final": m,
        "mean_overlap": eps,
        "converged": _done(m, params),
        "max_disc_rotation": float(np.max(np.abs(st.theta[free]), initial=0.0)),
        "history": history[-50:],
        "seconds": time.perf_counter() - t0,
    }
    return SettleResult(
        x=st.x.copy(),
        y=st.y.copy(),
        radius=st.radius.copy(),
        walls=np.array(vessel_box(sim)),
        clump_x=st.clump_x.copy(),
        clump_y=st.clump_y.copy(),
        clump_rotation=st.clump_theta.copy(),
        contacts=contacts,
        stats=stats,
    )
