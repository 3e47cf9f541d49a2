"""Plain progress lines of a compression test, for logs that are not a terminal.

A run at the paper's size takes an hour or more, often under ``nohup`` or a batch scheduler,
where a redrawn progress bar shows nothing until the end. :class:`ProgressLog` turns the run's
history samples into one line every ``every`` seconds of wall time (the demo's run, scale 0.1,
one line, wrapped here)::

    step 18350  ε 4.040 ‰  σ 4.026 MPa  peak 4.026 MPa at 4.040 ‰  cracks 16 (16 T, 0 S)
    3518 steps/s  4.0 s

:func:`progress_line` formats one such line from the numbers alone, so a workflow that reads a
live run store (``history`` group) writes the same line as the run itself.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable


def _clock(seconds: float) -> str:
    """``h:mm:ss``-style duration: ``1h02m03s``, ``14m10s`` or ``9.5 s``."""
    if seconds < 60.0:
        return f"{seconds:.1f} s"
    m, s = divmod(round(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s"


def progress_line(
    *,
    step: int,
    strain: float,
    stress: float,
    peak_stress: float,
    peak_strain: float,
    cracks_tensile: int,
    cracks_shear: int,
    steps_per_s: float,
    elapsed_s: float | None,
) -> str:
    """One progress line: step, axial strain [‰], axial stress [MPa], the peak so far, cracks
    (tensile T, shear S), the recent rate [steps/s] and the elapsed wall time.

    Inputs in SI units as in the ``history`` group (strain [-], stress [Pa]); a rate that is
    not known (not finite, or negative) is left out.
    """
    parts = [
        f"step {step}",
        f"ε {strain * 1e3:.3f} ‰",
        f"σ {stress / 1e6:.3f} MPa",
        f"peak {peak_stress / 1e6:.3f} MPa at {peak_strain * 1e3:.3f} ‰",
        f"cracks {cracks_tensile + cracks_shear} ({cracks_tensile} T, {cracks_shear} S)",
    ]
    if math.isfinite(steps_per_s) and steps_per_s >= 0.0:  # 0: stalled, worth seeing
        parts.append(f"{steps_per_s:.0f} steps/s")
    if elapsed_s is not None:
        parts.append(_clock(elapsed_s))
    return "  ".join(parts)


def sample_line(st: object, steps_per_s: float = math.nan) -> str:
    """:func:`progress_line` of a store's latest sample (an object with the attributes of
    ``mcsflow.io.status.RunStatus``: ``step``, ``strain``, ``stress``, ``peak_stress``,
    ``peak_strain``, ``cracks_tensile``, ``cracks_shear``), without an elapsed time."""
    return progress_line(
        step=int(st.step),  # type: ignore[attr-defined]
        strain=float(st.strain),  # type: ignore[attr-defined]
        stress=float(st.stress),  # type: ignore[attr-defined]
        peak_stress=float(st.peak_stress),  # type: ignore[attr-defined]
        peak_strain=float(st.peak_strain),  # type: ignore[attr-defined]
        cracks_tensile=int(st.cracks_tensile),  # type: ignore[attr-defined]
        cracks_shear=int(st.cracks_shear),  # type: ignore[attr-defined]
        steps_per_s=steps_per_s,
        elapsed_s=None,
    )


class ProgressLog:
    """Writes :func:`progress_line` through ``say`` at most once every ``every`` seconds.

    Call :meth:`sample` with each history sample (any object with the ``history`` row's
    ``step``, ``strain``, ``stress``, ``cracks_tensile`` and ``cracks_shear``). The rate is
    measured from the previous line (or the first sample) to this one (steps / wall time), so
    it includes everything the run does between blocks. ``every`` = 0 writes a line at every
    sample. ``clock`` is the wall clock [s] (injectable for tests).
    """

    def __init__(
        self,
        say: Callable[[str], None],
        every: float,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if not every >= 0.0:
            raise ValueError(f"progress interval must be >= 0 s, got {every}")
        self.say = say
        self.every = float(every)
        self.clock = clock
        self.t0 = clock()
        self.peak_stress = -math.inf
        self.peak_strain = 0.0
        self._t_line = self.t0  # wall time of the last line (the start before the first)
        self._ref: tuple[float, int] | None = None  # (wall time, step) the rate is taken from
        self.lines = 0

    def sample(self, p: object) -> None:
        """Take one history sample; writes a line if ``every`` seconds passed since the last."""
        stress = float(p.stress)  # type: ignore[attr-defined]
        strain = float(p.strain)  # type: ignore[attr-defined]
        step = int(p.step)  # type: ignore[attr-defined]
        if stress > self.peak_stress:
            self.peak_stress, self.peak_strain = stress, strain
        now = self.clock()
        if self._ref is None:  # the first sample: the rate is measured from here
            self._ref = (now, step)
        if now - self._t_line < self.every:
            return
        t_ref, s_ref = self._ref
        rate = (step - s_ref) / (now - t_ref) if now > t_ref else math.nan
        self.say(
            progress_line(
                step=step,
                strain=strain,
                stress=stress,
                peak_stress=self.peak_stress,
                peak_strain=self.peak_strain,
                cracks_tensile=int(p.cracks_tensile),  # type: ignore[attr-defined]
                cracks_shear=int(p.cracks_shear),  # type: ignore[attr-defined]
                steps_per_s=rate,
                elapsed_s=now - self.t0,
            )
        )
        self._t_line = now
        self._ref = (now, step)
        self.lines += 1
