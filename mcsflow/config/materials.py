"""Configuration of the contact classes: Table 2 defaults with optional per-class overrides."""

from __future__ import annotations

from typing import Self

from pydantic import Field, model_validator

from mcsflow.config.base import Section


class ClassOverride(Section):
    """Values that replace the Table 2 defaults of one contact class (all optional)."""

    emod: float | None = Field(None, gt=0.0, description="effective modulus E* = Ē* [Pa]")
    kratio: float | None = Field(None, gt=0.0, description="stiffness ratio κ* = κ̄* [1]")
    friction: float | None = Field(None, ge=0.0, description="friction coefficient μ [1]")
    pb_ten_mean: float | None = Field(None, gt=0.0, description="bond tensile strength mean [Pa]")
    pb_ten_std: float | None = Field(None, ge=0.0, description="bond tensile strength std [Pa]")
    pb_coh_mean: float | None = Field(None, gt=0.0, description="bond cohesion mean [Pa]")
    pb_coh_std: float | None = Field(None, ge=0.0, description="bond cohesion std [Pa]")
    radius_multiplier: tuple[float, float] | None = Field(
        None, description="λ̄ drawn uniformly in [low, high] per bond [1]"
    )

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.radius_multiplier is not None:
            lo, hi = self.radius_multiplier
            if not (0.0 < lo <= hi <= 1.0):
                raise ValueError("radius_multiplier must satisfy 0 < low <= high <= 1")
        return self


class MaterialsConfig(Section):
    """Contact-class parameters; defaults from the shipped Table 2 data file."""

    table: str = Field(
        "default",
        description="'default' (shipped Table 2) or a TOML path with the same layout",
    )
    sand_sand: ClassOverride = Field(default_factory=ClassOverride)
    sand_calcite: ClassOverride = Field(default_factory=ClassOverride)
    calcite_calcite: ClassOverride = Field(default_factory=ClassOverride)
    wall: ClassOverride = Field(
        default_factory=ClassOverride,
        description="disc-wall contacts (platens, vessel): linear part only",
    )
