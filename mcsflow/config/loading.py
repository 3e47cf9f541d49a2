"""Configuration of the uniaxial compression test (section 4 of the paper)."""

from __future__ import annotations

import itertools
import math
from typing import Self

from pydantic import Field, model_validator

from mcsflow.config.base import Section


class LoadingConfig(Section):
    """Platen-driven uniaxial compression with monitoring snapshots and a post-peak stop rule."""

    # one Field per key, declared as in every section (config/specimen.py): alike in shape only
    platen_speed: float = Field(
        0.05,
        gt=0.0,
        description="speed of each platen toward the other [m/s] (PFC studies: about 0.05)",
    )
    platen_ramp_strain: float = Field(
        5.0e-4,
        ge=0.0,
        description="the platens accelerate from rest to platen_speed along a half-cosine over "
        "the time in which full speed would compress the specimen by this axial strain [1] "
        "(0: full speed at once). Scale-free; 5e-4 spans about four periods of the stress wave "
        "that a sudden start rings with (0.125 per mille in strain): docs/run.md",
    )
    stop_fraction: float = Field(
        0.7, gt=0.0, lt=1.0, description="stop after the peak when stress < this * peak [1]"
    )
    stop_min_strain: float = Field(
        1.0e-3,
        ge=0.0,
        description="the post-peak stop rule is armed only past this axial strain [1]: the platen "
        "start sends a stress wave whose first maximum would otherwise count as the peak",
    )
    strain_limit: float = Field(0.01, gt=0.0, lt=0.5, description="stop at this axial strain [1]")
    monitoring_strains: tuple[float, ...] = Field(
        (1.0e-3, 2.0e-3, 3.0e-3, 3.4e-3, 3.6e-3),
        description="axial strains that take full snapshots (paper A-E) [1]",
    )
    relax_steps: int = Field(
        2000, ge=0, description="relaxation steps after removing the vessel side walls [1]"
    )
    relax_time: float | None = Field(
        None,
        ge=0.0,
        description="relaxation time [s] instead of relax_steps (leave relax_steps unset): "
        "ceil(relax_time / dt) steps, "
        "so studies at other time steps relax for the same time (the freed specimen rings, and "
        "where loading starts in that ringing moves the peak: docs/timestep.md)",
    )
    relax_damping: float | None = Field(
        None,
        ge=0.0,
        lt=1.0,
        description="local damping alpha during the relaxation [1]; default: the engine's. "
        "With the low AE damping the freed specimen still rings laterally when loading starts; "
        "a high value (0.7, PFC's default) settles most of it first (docs/run.md)",
    )

    @model_validator(mode="after")
    def _check(self) -> Self:
        s = self.monitoring_strains
        if any(b <= a for a, b in itertools.pairwise(s)):
            raise ValueError("monitoring_strains must be strictly increasing")
        if s and (s[0] <= 0 or s[-1] >= self.strain_limit):
            raise ValueError("monitoring_strains must lie in (0, strain_limit)")
        if self.stop_min_strain > self.strain_limit:
            raise ValueError("stop_min_strain must not exceed strain_limit")
        # a study's dump carries both keys: relax_steps at its default does not conflict
        default_steps = type(self).model_fields["relax_steps"].default
        if self.relax_time is not None and self.relax_steps != default_steps:
            raise ValueError("relax_steps and relax_time: give one of them")
        return self

    def relaxation_steps(self, dt: float) -> int:
        """Steps of the relaxation at time step ``dt`` [s]: ``relax_steps``, or
        ceil(``relax_time`` / dt) when the study gives a time (a rounding guard keeps an exact
        multiple of dt from taking one step more)."""
        if self.relax_time is None:
            return self.relax_steps
        return math.ceil(self.relax_time / dt * (1.0 - 1e-12))
