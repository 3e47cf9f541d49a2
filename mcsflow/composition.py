"""Model composition from lab porosity and pore filling (paper section 2.1.2, eqs 1-6).

All fractions are dimensionless area fractions of the 2-D model (unit thickness).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

from mcsflow.errors import ConfigError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from mcsflow.config.composition import CompositionConfig


def pore_filling_from_masses(
    masses: Sequence[float], calcite_density: float, pore_volume: float
) -> float:
    """Eqs 1-2: P = (Σ m_i / ρ_CaCO3) / V_pore.

    ``masses`` in kg (one per cementation cycle), ``calcite_density`` in kg/m^3,
    ``pore_volume`` in m^3. Raises :class:`ConfigError` if P is not in (0, 1).
    """
    if calcite_density <= 0 or pore_volume <= 0:
        raise ConfigError("composition: calcite_density and pore_volume must be positive")
    if any(m < 0 for m in masses):
        raise ConfigError("composition.calcite_masses: masses must be non-negative")
    p = (sum(masses) / calcite_density) / pore_volume
    if not 0.0 < p < 1.0:
        raise ConfigError(
            f"composition.calcite_masses: pore filling {p:.4g} from the masses is outside (0, 1)"
        )
    return p


def porosity_2d(n_lab: float) -> float:
    """Eq 3 (Wang's conversion): n_2d = 0.42 n_lab² + 0.25 n_lab."""
    if not 0.0 < n_lab < 1.0:
        raise ConfigError(f"composition.n_lab: {n_lab} is outside (0, 1)")
    return 0.42 * n_lab**2 + 0.25 * n_lab


@dataclass(frozen=True, slots=True)
class Composition:
    """Area fractions of the 2-D model.

    ``n_lab`` lab porosity; ``pore_filling`` P (eq 1); ``n_2d`` 2-D porosity (eq 3);
    ``calcite_fraction`` CaCO3 = P n_2d (eq 4); ``sand_fraction`` 1 − CaCO3 (eq 5);
    ``n_sand`` = n_2d (1 − P), the porosity left after filling (eq 6).
    """

    n_lab: float
    pore_filling: float
    n_2d: float
    calcite_fraction: float
    sand_fraction: float
    n_sand: float

    @property
    def solid_fraction(self) -> float:
        """Area fraction of solids (sand + calcite) in the vessel: 1 − n_sand."""
        return 1.0 - self.n_sand

    @property
    def sand_solid_fraction(self) -> float:
        """Area fraction of sand discs in the vessel: 1 − n_2d (the skeleton before filling)."""
        return 1.0 - self.n_2d

    def as_dict(self) -> dict[str, float]:
        """All fields as a plain dict."""
        return asdict(self)


def compose(n_lab: float, pore_filling: float) -> Composition:
    """Eqs 3-6 from lab porosity ``n_lab`` and pore filling ``pore_filling`` (both in (0, 1))."""
    if not 0.0 < pore_filling < 1.0:
        raise ConfigError(f"composition.pore_filling: {pore_filling} is outside (0, 1)")
    n2 = porosity_2d(n_lab)
    calcite = pore_filling * n2
    return Composition(
        n_lab=n_lab,
        pore_filling=pore_filling,
        n_2d=n2,
        calcite_fraction=calcite,
        sand_fraction=1.0 - calcite,
        n_sand=n2 * (1.0 - pore_filling),
    )


def composition_from_config(cfg: CompositionConfig) -> Composition:
    """Composition of a study's ``[composition]`` section (pore filling given, or eqs 1-2)."""
    if cfg.calcite_masses is not None:
        assert cfg.pore_volume is not None
        p = pore_filling_from_masses(cfg.calcite_masses, cfg.calcite_density, cfg.pore_volume)
    else:
        assert cfg.pore_filling is not None
        p = cfg.pore_filling
    return compose(cfg.n_lab, p)
