"""Configuration of the model composition (paper eqs 1-6)."""

from __future__ import annotations

from typing import Self

from pydantic import Field, model_validator

from mcsflow.config.base import Section


class CompositionConfig(Section):
    """Lab porosity and pore filling, or the calcite masses that give the pore filling (eq 1-2)."""

    n_lab: float = Field(0.405, gt=0.0, lt=1.0, description="laboratory (3-D) porosity [1]")
    pore_filling: float | None = Field(
        0.182,
        gt=0.0,
        lt=1.0,
        description="pore filling fraction P = V_CaCO3 / V_pore [1] (eq 1); omit to derive it "
        "from calcite_masses, calcite_density and pore_volume",
    )
    calcite_masses: tuple[float, ...] | None = Field(
        None, description="CaCO3 mass precipitated in each cementation cycle [kg] (eq 2)"
    )
    calcite_density: float = Field(2710.0, gt=0.0, description="density of CaCO3 [kg/m^3] (eq 2)")
    pore_volume: float | None = Field(
        None, gt=0.0, description="pore volume of the lab specimen [m^3] (eq 1)"
    )

    @model_validator(mode="after")
    def _one_source(self) -> Self:
        if self.calcite_masses is not None:
            if self.pore_volume is None:
                raise ValueError("calcite_masses needs pore_volume")
            if any(m < 0 for m in self.calcite_masses):
                raise ValueError("calcite_masses must be non-negative")
        elif self.pore_filling is None:
            raise ValueError("give pore_filling, or calcite_masses with pore_volume")
        return self
