"""Plain progress lines of a run (``mcsflow.loading.progress``), on an injected clock."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from mcsflow.loading.progress import ProgressLog, progress_line


@dataclass
class Sample:
    step: int
    strain: float
    stress: float
    cracks_tensile: int = 0
    cracks_shear: int = 0


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_line_names_every_quantity_in_its_unit() -> None:
    line = progress_line(
        step=120000,
        strain=2.1e-3,
        stress=2.81e6,
        peak_stress=2.9e6,
        peak_strain=2.0e-3,
        cracks_tensile=290,
        cracks_shear=22,
        steps_per_s=41.6,
        elapsed_s=850.0,
    )
    assert line == (
        "step 120000  ε 2.100 ‰  σ 2.810 MPa  peak 2.900 MPa at 2.000 ‰  "
        "cracks 312 (290 T, 22 S)  42 steps/s  14m10s"
    )


def _line(rate: float, elapsed: float | None) -> str:
    return progress_line(
        step=1, strain=0.0, stress=0.0, peak_stress=0.0, peak_strain=0.0,
        cracks_tensile=0, cracks_shear=0, steps_per_s=rate, elapsed_s=elapsed,
    )  # fmt: skip


@pytest.mark.parametrize("rate", [math.nan, -3.0, math.inf])
def test_unknown_rate_is_left_out(rate: float) -> None:
    line = _line(rate, 3725.0)
    assert "steps/s" not in line and line.endswith("  1h02m05s")


def test_a_stalled_run_shows_zero_and_no_elapsed_time_is_left_out() -> None:
    assert _line(0.0, None).endswith("cracks 0 (0 T, 0 S)  0 steps/s")
    assert _line(0.0, 9.54).endswith("  0 steps/s  9.5 s")


def test_a_line_every_interval_with_the_rate_since_the_last() -> None:
    said: list[str] = []
    clock = Clock()
    log = ProgressLog(said.append, 60.0, clock=clock)
    # samples every 20 s of wall time, 1,000 steps apart; the stress peaks at the third
    stresses = [1e6, 2e6, 3e6, 2.5e6, 2e6, 1e6, 0.5e6]
    for k, s in enumerate(stresses):
        clock.t = 100.0 + 20.0 * (k + 1)
        log.sample(Sample(step=1000 * (k + 1), strain=1e-4 * (k + 1), stress=s, cracks_tensile=k))
    # lines at 60 s (third sample) and 120 s (sixth); the seventh is 20 s after the last line
    assert log.lines == 2 and len(said) == 2
    # the first rate: from the first sample (20 s, step 1000) to the third (60 s, step 3000)
    assert said[0].startswith("step 3000  ε 0.300 ‰  σ 3.000 MPa  peak 3.000 MPa at 0.300 ‰")
    assert "  50 steps/s  1m00s" in said[0]
    # the second: from the first line (60 s, step 3000) to 120 s, step 6000; the peak is kept
    assert said[1].startswith("step 6000  ε 0.600 ‰  σ 1.000 MPa  peak 3.000 MPa at 0.300 ‰")
    assert "cracks 5 (5 T, 0 S)  50 steps/s  2m00s" in said[1]


def test_zero_interval_writes_every_sample() -> None:
    said: list[str] = []
    clock = Clock()
    log = ProgressLog(said.append, 0.0, clock=clock)
    for k in range(4):
        clock.t += 1.0
        log.sample(Sample(step=10 * (k + 1), strain=0.0, stress=0.0))
    assert [line.split("  ")[0] for line in said] == ["step 10", "step 20", "step 30", "step 40"]
    assert "steps/s" not in said[0] and "  10 steps/s  " in said[1]


@pytest.mark.parametrize("every", [-1.0, math.nan])
def test_bad_interval_is_refused(every: float) -> None:
    with pytest.raises(ValueError, match="progress interval"):
        ProgressLog(print, every)
