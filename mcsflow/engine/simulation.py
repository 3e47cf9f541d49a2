"""The stateful engine layer: owns the arrays, runs blocks of steps, hands out cracks and AE taps.

:class:`Simulation` is composed of mixins, one concept each (docs/engine.md, "Module map"):
:class:`~mcsflow.engine.buffers.ModelBuffers` (arrays, bundles, neighbour rebuilds),
:class:`~mcsflow.engine.bodies.Bodies` (bonds, walls, radii),
:class:`~mcsflow.engine.diagnostics.Diagnostics` (energies, unbalanced force, critical step,
contacts), :class:`~mcsflow.engine.quasistatic.QuasiStatic` (genesis controls: friction
override, scaled masses, radius growth, wall servo, balance and cell stress),
:class:`~mcsflow.engine.events.EventOutput` (crack and AE-tap rows) and
:class:`~mcsflow.engine.restart.Restart` (state save and restore). This module holds the
constructor, the time step and ``run``.

See ``docs/engine.md`` for the model (PFC linear parallel bond, pfc-lpbm-and-ae.md §1), the order
of work inside a step and the checkpoint contract.
"""

from __future__ import annotations

import math

import numpy as np

from mcsflow.config.engine import STABLE_FACTOR, EngineConfig
from mcsflow.engine.bodies import THICKNESS_M, Bodies, pairs_within
from mcsflow.engine.buffers import ModelBuffers
from mcsflow.engine.diagnostics import Diagnostics
from mcsflow.engine.events import BODY_TAP_COLUMNS, CRACK_COLUMNS, TAP_COLUMNS, EventOutput
from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.step import compute_forces, run_block
from mcsflow.engine.quasistatic import QuasiStatic
from mcsflow.engine.restart import Restart
from mcsflow.engine.state import DemState
from mcsflow.errors import RunError
from mcsflow.materials import MaterialTable

__all__ = [
    "BODY_TAP_COLUMNS",
    "CRACK_COLUMNS",
    "TAP_COLUMNS",
    "THICKNESS_M",
    "Simulation",
    "pairs_within",
]


def _checked_damping(value: float, key: str) -> float:
    """Local damping α as a float, or a one-line :class:`RunError` naming ``key`` if it is
    outside [0, 1)."""
    if not 0.0 <= value < 1.0:
        raise RunError(f"{key}: must be in [0, 1), got {value}")
    return float(value)


class Simulation(Restart, Diagnostics, QuasiStatic, Bodies, EventOutput):
    """A running 2-D bonded DEM model (discs, clumps, walls, parallel bonds, AE taps).

    Parameters
    ----------
    state: the initial :class:`DemState` (its arrays are owned and updated in place).
    table: contact-class parameters (Table 2) for the linear part and new bonds.
    damping: local damping α [1] (pfc-lpbm-and-ae.md: α = π / (2 Q_s), eq 15).
    dt: time step [s]; default ``safety`` × :meth:`critical_timestep`; refused above √2 times it.
    safety: multiple of the critical step used when ``dt`` is None (at most √2) [1].
    threads: numba threads (0 = all available).
    window_max: W_max, steps of AE tap rows after each crack (offsets 0..W_max).
    skin: Verlet skin [m] (default 0.4 × mean radius).
    gravity: body acceleration (gx, gy) [m/s²].
    taps: record AE taps (cracks are always recorded).
    vmax: a disc faster than this [m/s] (or NaN) stops the run with :class:`RunError`.
    crack_capacity, tap_capacity: initial rows of the kernel's crack and tap buffers (they grow
    on demand; small values only make the Python layer collect more often).
    """

    def __init__(
        self,
        state: DemState,
        table: MaterialTable,
        *,
        damping: float,
        dt: float | None = None,
        safety: float = 0.8,
        threads: int = 0,
        window_max: int = 200,
        skin: float | None = None,
        gravity: tuple[float, float] = (0.0, 0.0),
        taps: bool = True,
        vmax: float = 1.0e3,
        crack_capacity: int = 1024,
        tap_capacity: int = 65536,
        _restore: dict[str, np.ndarray] | None = None,
    ) -> None:
        damping = _checked_damping(damping, "engine.damping")
        if window_max < 0:
            raise RunError(f"output.ae_window_max: must be >= 0, got {window_max}")
        self.state = state
        self.table = table
        self.threads = int(threads)
        self.safety = float(safety)
        n = state.n_discs
        self._classes = L.Classes(
            np.ascontiguousarray(table.column("emod")),
            np.ascontiguousarray(table.column("kratio")),
            np.ascontiguousarray(table.column("friction")),
        )
        self._iv = np.zeros(L.IV_SIZE, dtype=np.int64)
        self._fp = np.zeros(L.FP_SIZE, dtype=np.float64)
        if skin is None:
            skin = 0.4 * float(np.mean(state.radius)) if n else 1e-3
        self._fp[L.FP_ALPHA] = damping
        self._fp[L.FP_SKIN] = skin
        self._fp[L.FP_GX], self._fp[L.FP_GY] = gravity
        self._fp[L.FP_VMAX] = vmax
        self._iv[L.IV_TAPS_ON] = 1 if taps else 0
        self._iv[L.IV_WMAX] = window_max
        self._pending_cracks: list[dict[str, np.ndarray]] = []
        self._pending_taps: list[dict[str, np.ndarray]] = []
        self._pending_body: list[dict[str, np.ndarray]] = []
        self._tap_rows_out = 0  # global tap rows handed out so far
        self._crack_rows_out = 0
        if _restore is not None:
            self._restore(_restore)
            return
        self._alloc(n)
        self._alloc_taps(max(2, crack_capacity), max(8, tap_capacity))
        self._status(self._rebuild())
        if dt is None:
            dt = self.safety * self.critical_timestep()
        self.dt = dt
        with self._threads():
            compute_forces(*self._bundles_forces(), 0.0)

    @classmethod
    def from_config(
        cls,
        state: DemState,
        table: MaterialTable,
        engine: EngineConfig,
        *,
        window_max: int = 200,
        gravity: tuple[float, float] = (0.0, 0.0),
        taps: bool = True,
    ) -> Simulation:
        """A simulation with the ``[engine]`` section's damping (α from Q_s, eq 15), time step
        (or safety factor), skin (``skin_ratio`` × mean radius) and threads; ``window_max`` is
        ``output.ae_window_max``."""
        skin = engine.skin_ratio * float(np.mean(state.radius)) if state.n_discs else None
        return cls(
            state,
            table,
            damping=engine.alpha,
            dt=engine.timestep,
            safety=engine.safety_factor,
            threads=engine.threads,
            window_max=window_max,
            skin=skin,
            gravity=gravity,
            taps=taps,
        )

    # ------------------------------------------------------------------ time
    @ModelBuffers.dt.setter
    def dt(self, value: float) -> None:
        """Set Δt [s] (positive, finite, at most √2 × the critical step, ``STABLE_FACTOR``)."""
        crit = self.critical_timestep()
        if not (value > 0.0 and math.isfinite(value)):
            raise RunError(f"engine.timestep: must be positive and finite, got {value}")
        top = STABLE_FACTOR * crit
        if value > top:
            raise RunError(
                f"engine.timestep: {value:.4g} s is above the stable step {top:.4g} s "
                f"(sqrt(2) x the critical step {crit:.4g} s)"
            )
        self._fp[L.FP_DT] = value

    @property
    def time(self) -> float:
        """Simulated time [s] = step × Δt."""
        return self.step * self.dt

    @property
    def damping(self) -> float:
        """Local damping α [1]."""
        return float(self._fp[L.FP_ALPHA])

    @damping.setter
    def damping(self, value: float) -> None:
        """Set α [1] for the steps that follow (in [0, 1))."""
        self._fp[L.FP_ALPHA] = _checked_damping(value, "damping")

    @property
    def window_max(self) -> int:
        """W_max [steps] of the AE taps."""
        return int(self._iv[L.IV_WMAX])

    @property
    def n_rebuilds(self) -> int:
        """Neighbour-list rebuilds so far."""
        return int(self._iv[L.IV_REBUILDS])

    # ------------------------------------------------------------------ running
    def run(self, nsteps: int) -> None:
        """Advance ``nsteps`` steps in compiled blocks (buffers grow, never lose a row)."""
        target = self.step + int(nsteps)
        while self.step < target:
            with self._threads():
                st = int(
                    run_block(
                        *self._bundles(), self._classes, self._iv, self._fp, target - self.step
                    )
                )
            if st == L.ST_OK:
                continue
            if st == L.ST_RUNAWAY:
                self._status(st)
            elif st == L.ST_NEED_PAIRS:
                self._grow_pairs(int(self._iv[L.IV_NEED]))
            elif st == L.ST_NEED_WALLC:
                self._grow_wc(int(self._iv[L.IV_NEED]))
            elif st in (L.ST_BUFFERS_FULL, L.ST_NEED_TAPS):
                self._collect()
                self._grow_taps(int(self._iv[L.IV_NEED]) if st == L.ST_NEED_TAPS else 0)
        self._sync_bonds()
