"""Configuration of the moment-tensor acoustic-emission analysis (section 3 of the paper)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mcsflow.config.base import Section


class AEConfig(Section):
    """Event windows and clustering rules (Hazzard & Young; pfc-lpbm-and-ae.md section 2)."""

    window: Literal["shear_wave", "steps"] = Field(
        "shear_wave",
        description="crack duration: 'shear_wave' t_d = 2 R_max / (0.5 V_s) (eq 16), or 'steps'",
    )
    window_steps: int = Field(30, ge=1, description="fixed crack duration when window='steps' [1]")
    cluster: Literal["shared_disc", "contact", "distance"] = Field(
        "contact",
        description="join rule: share a source disc; or also break a contact of the event's "
        "source discs; or also fall within cluster_radii radii of the event centre",
    )
    cluster_radii: float = Field(
        3.0, gt=0.0, description="distance rule: radius multiple around the event centre [1]"
    )
