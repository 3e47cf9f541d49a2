"""Configuration of specimen genesis: sand PSD, calcite crystals (eqs 7-13), packing, bonding."""

from __future__ import annotations

from typing import Self

from pydantic import Field, model_validator

from mcsflow.config.base import Section
from mcsflow.config.engine import STABLE_FACTOR


class SandConfig(Section):
    """Sand discs sampled from a particle size distribution (Fig 3)."""

    psd: str = Field(
        "default",
        description="particle size distribution: 'default' (shipped fine sand) or a CSV path with "
        "columns size_mm, percent_passing (by mass), relative to the study file",
    )
    density: float = Field(2650.0, gt=0.0, description="sand grain density [kg/m^3]")
    psd_tolerance: float = Field(
        3.0, gt=0.0, description="max allowed deviation of the generated curve [percent passing]"
    )


class CalciteConfig(Section):
    """Irregular calcite crystals as rigid clumps of seed discs (eqs 7-13)."""

    r_min: float = Field(7.5e-5, gt=0.0, description="minimum crystal radius R_min [m]")
    r_max: float = Field(5.0e-4, gt=0.0, description="maximum crystal radius R_max [m]")
    gamma: float = Field(0.25, gt=0.0, lt=1.0, description="shape factor gamma (eq 9) [1]")
    n_vertices: int = Field(8, ge=3, description="mean polygon vertex count N (eq 10) [1]")
    n_vertices_std: int = Field(2, ge=0, description="vertex count half-range N_std (eq 10) [1]")
    axis_ratio: tuple[float, float] = Field(
        (1.0, 1.0),
        description="range of the initial body's axis ratio (1 = circle, up to 2 = ellipse) [1]",
    )
    density: float = Field(2710.0, gt=0.0, description="calcite density [kg/m^3]")
    seed_radius_factor: float = Field(
        0.5, gt=0.0, le=1.0, description="seed disc radius as a fraction of R_min [1]"
    )

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.r_min >= self.r_max:
            raise ValueError(f"r_min ({self.r_min}) must be smaller than r_max ({self.r_max})")
        if self.n_vertices - self.n_vertices_std < 3:
            raise ValueError("n_vertices - n_vertices_std must be at least 3")
        lo, hi = self.axis_ratio
        if not (1.0 <= lo <= hi <= 2.0):
            raise ValueError("axis_ratio must satisfy 1 <= low <= high <= 2")
        return self


class PackingConfig(Section):
    """Radius-growth packing in the vessel, isotropic stress by radius scaling (Potyondy &
    Cundall), floaters, frictional relaxation with a wall servo."""

    isotropic_stress: float = Field(
        5.0e4, gt=0.0, description="isotropic stress installed after growth [Pa]"
    )
    stress_tolerance: float = Field(
        0.5, gt=0.0, lt=1.0, description="relative tolerance on the isotropic stress [1]"
    )
    min_contacts: int = Field(3, ge=0, description="floater limit: fewest contacts per disc [1]")
    porosity_tolerance: float = Field(
        0.005, gt=0.0, description="allowed deviation from the target porosity [1]"
    )
    max_steps: int = Field(
        20_000,
        gt=0,
        description="cap on the frictionless genesis steps (growth + servo + floaters) [1]",
    )
    initial_radius_factor: float = Field(
        0.75,
        gt=0.0,
        lt=1.0,
        description="sand discs are first placed without overlap at this fraction of their "
        "radius, then grown [1]",
    )
    growth_steps: int = Field(3000, ge=1, description="steps over which radii grow to full [1]")
    settle_steps: int = Field(
        3000, ge=0, description="at most this many steps to settle after growth [1]"
    )
    radius_servo: bool = Field(
        True,
        description="install the isotropic stress by local radius scaling with the walls fixed "
        "(false: by the frictionless wall servo; at scale 1 that leaves the interior at several "
        "times the stress)",
    )
    radius_servo_tolerance: float = Field(
        0.2,
        gt=0.0,
        lt=1.0,
        description="radius servo done when the box's contact pressure is within this fraction "
        "of the stress (and 90 % of its cells within twice that) [1]",
    )
    radius_servo_cell: float = Field(
        12.0, ge=1.0, description="radius servo cell size in median sand diameters [1]"
    )
    servo_gain: float = Field(
        0.3, gt=0.0, le=1.0, description="wall servo relaxation factor (fraction per step) [1]"
    )
    servo_strain_per_step: float = Field(
        4.0e-6,
        gt=0.0,
        le=1.0e-4,
        description="fastest wall motion per step as a fraction of the shorter box side [1]",
    )
    floater_max_growth: float = Field(
        0.1,
        ge=0.0,
        le=0.5,
        description="a floater grows by at most this fraction of its radius to touch [1]",
    )
    floater_rounds: int = Field(2, ge=0, description="rounds of floater growth + cycling [1]")
    check_every: int = Field(
        200, ge=1, description="steps between checks of the relaxation limits [1]"
    )
    ke_ratio: float = Field(
        1.0e-4, gt=0.0, description="relaxed when kinetic/strain energy falls below this [1]"
    )
    unbalanced_ratio: float = Field(
        1.0e-2, gt=0.0, description="relaxed when mean unbalanced/mean contact force is below [1]"
    )
    damping: float = Field(0.7, ge=0.0, lt=1.0, description="local damping during genesis [1]")
    safety_factor: float | None = Field(
        None,
        gt=0.0,
        le=STABLE_FACTOR,
        description="genesis time step as a multiple of the critical step estimate (null: "
        "[engine] safety_factor); lets a study load at another step from the same specimen [1]",
    )
    friction: float | None = Field(
        None,
        ge=0.0,
        description="disc-disc friction coefficient during the final relaxation (null: Table 2's "
        "value per contact class) [1]",
    )
    fix_spin: bool = Field(
        True,
        description="hold disc rotations during the final relaxation (PFC ball fix spin; with "
        "free spin the frictional packing creeps by rolling)",
    )
    relax_max_steps: int = Field(
        4_000,
        gt=0,
        description="cap on the steps of the final frictional relaxation; if it does not reach "
        "the limits by then the frictionless hand-off state is kept [1]",
    )


class BondingConfig(Section):
    """Parallel bonds at contacts and near-contacts, strengths per Table 2 (eqs 14-16)."""

    gap_ratio: float = Field(
        0.05,
        ge=0.0,
        description="near-contact tolerance: bond pairs with gap < gap_ratio * min(R1, R2) [1]",
    )
    friction_angle: float = Field(
        0.0, ge=0.0, lt=90.0, description="bond friction angle phi_bar [deg] (PFC default 0)"
    )
    moment_factor: float = Field(
        1.0, ge=0.0, le=1.0, description="moment-contribution factor beta_bar [1]"
    )
    strength_floor: float = Field(
        0.1,
        gt=0.0,
        lt=1.0,
        description="Gaussian strengths are truncated below this fraction of their mean [1]",
    )
