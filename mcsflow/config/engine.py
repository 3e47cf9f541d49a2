"""Configuration of the DEM engine: damping, time step, neighbour search, threads."""

from __future__ import annotations

import math
from typing import Self

from pydantic import Field, model_validator

from mcsflow.config.base import Section

STABLE_FACTOR = math.sqrt(2.0)
"""Largest Δt / critical step estimate a run accepts, and the largest ``safety_factor`` [1].

Each body's step √(m/k) sums the stiffness k of all its contacts and bonds. In the equations of
motion M⁻¹K a row holds k/m on the diagonal and at most k/m off it, so (Gershgorin) the highest
frequency obeys ω² ≤ 2k/m and central differences, stable for Δt < 2/ω, are stable up to √2
times the estimate. Measured on the typical specimen, bonded and cracked: stable up to
2.1–2.2 times it (docs/timestep.md).
"""


class EngineConfig(Section):
    """Integration and neighbour-search settings (see pfc-lpbm-and-ae.md, damping and time step)."""

    # one Field per key, declared as in every section (config/specimen.py): alike in shape only
    quality_factor: float | None = Field(
        100.0,
        gt=0.0,
        description="seismic quality factor Q_s; sets local damping alpha = pi/(2 Q_s) (eq 15) [1]",
    )
    damping: float | None = Field(
        None,
        ge=0.0,
        lt=1.0,
        description="local damping alpha [1]; overrides quality_factor when given",
    )
    safety_factor: float = Field(
        0.8,
        gt=0.0,
        le=STABLE_FACTOR,
        description="time step as a multiple of the critical step estimate, at most sqrt(2) "
        "(the guaranteed-stable bound; measured limit 2.1-2.2, docs/timestep.md) [1]",
    )
    timestep: float | None = Field(
        None,
        gt=0.0,
        description="fixed time step [s]; refused if above sqrt(2) x the critical step; "
        "default: safety_factor * critical",
    )
    skin_ratio: float = Field(
        0.4, gt=0.0, le=2.0, description="Verlet skin as a fraction of the mean disc radius [1]"
    )
    threads: int = Field(0, ge=0, description="numba threads (0 = all cores) [1]")
    block_steps: int = Field(
        200, ge=1, description="steps advanced per compiled call (one Python turn) [1]"
    )

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.damping is None and self.quality_factor is None:
            raise ValueError("give quality_factor or damping")
        return self

    @property
    def alpha(self) -> float:
        """Local damping coefficient alpha [1] (eq 15: Q_s = pi / (2 alpha))."""
        import math

        if self.damping is not None:
            return self.damping
        assert self.quality_factor is not None
        return math.pi / (2.0 * self.quality_factor)
