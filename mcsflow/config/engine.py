"""Configuration of the DEM engine: damping, time step, neighbour search, threads."""

from __future__ import annotations

from typing import Self

from pydantic import Field, model_validator

from mcsflow.config.base import Section

SQRT2 = 2.0**0.5
"""The largest safety factor: ``mcsflow.engine.diagnostics.STABLE_FACTOR`` (the guaranteed-stable
multiple of the critical step estimate; config does not import the engine)."""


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
        le=SQRT2,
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
