"""Configuration of the moment-tensor acoustic-emission analysis (section 3 of the paper).

Defaults: window = "shear_wave" (t_d = 2 R_max / (0.5 V_s) per crack), cluster = "contact",
cluster_radii = 3, window_steps = 30 (the fixed window of one published PFC 5 code),
window_time = 1e-5 s, cracks_per_task = 1000, window_max_factor = 3.  See ``docs/ae.md``.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mcsflow.config.base import Section


class AEConfig(Section):
    """Event windows and clustering rules (Hazzard & Young; pfc-lpbm-and-ae.md section 2)."""

    window: Literal["shear_wave", "steps", "time"] = Field(
        "shear_wave",
        description="crack duration: 'shear_wave' t_d = 2 R_max / (0.5 V_s) (eq 16), "
        "'steps' (window_steps) or 'time' (window_time)",
    )
    window_steps: int = Field(30, ge=0, description="fixed crack duration when window='steps' [1]")
    window_time: float = Field(
        1e-5, ge=0.0, description="fixed crack duration when window='time' [s]"
    )
    cluster: Literal["shared_disc", "contact", "distance"] = Field(
        "contact",
        description="join rule: share a source disc; or also touch one of the event's source "
        "discs (break a bond of its contact ring); or also fall within cluster_radii radii of "
        "the event centre",
    )
    cluster_radii: float = Field(
        3.0, gt=0.0, description="distance rule: radius multiple around the event centre [1]"
    )
    cracks_per_task: int = Field(
        1000, ge=1, description="cracks per parallel task (does not change the result) [1]"
    )
    window_max_factor: float = Field(
        3.0,
        ge=1.0,
        description="W_max, the steps of AE taps after each crack, as a multiple of the longest "
        "crack window of this rule on the specimen (used when output.ae_window_max = 0): room "
        "for clustered events and for windows extended to hold their peak [1]",
    )
