"""Configuration of the specimen box."""

from __future__ import annotations

from pydantic import Field

from mcsflow.config.base import Section


class GeometryConfig(Section):
    """The vessel (and hence specimen) size; 2-D with unit thickness as in PFC2D."""

    width: float = Field(0.05, gt=0.0, description="specimen width [m]")
    height: float = Field(0.10, gt=0.0, description="specimen height [m]")
    thickness: float = Field(1.0, gt=0.0, description="out-of-plane thickness t [m] (PFC2D: 1)")
    scale: float = Field(
        1.0,
        gt=0.0,
        le=1.0,
        description="factor on width and height, particle sizes kept [1] (CLI --scale)",
    )
