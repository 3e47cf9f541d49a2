"""Contact classes and the deformability method (paper Table 2, eqs 14-16).

Three bonded contact classes (sand-sand, sand-calcite, calcite-calcite) plus the disc-wall class.
Their parameters ship as a data file (``mcsflow/data/table2.toml``) and can be overridden per
class in the study's ``[materials]`` section.

Deformability method (PFC ``linearpbond``, 2-D, thickness t):
  linear part     k_n = A E* / L,  k_s = k_n / κ*,   A = 2 min(R1, R2) t,  L = R1 + R2 (disc-disc),
                  L = R and A = 2 R t (disc-wall)
  parallel bond   k̄_n = Ē* / L,    k̄_s = k̄_n / κ̄*   (stiffness per unit area, Pa/m)
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from enum import IntEnum
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from mcsflow.errors import ConfigError

if TYPE_CHECKING:
    from mcsflow.config.materials import MaterialsConfig

FloatArray = npt.NDArray[np.float64]


class ContactClass(IntEnum):
    """Integer ids of the contact classes, as the engine kernels see them."""

    SAND_SAND = 0
    SAND_CALCITE = 1
    CALCITE_CALCITE = 2
    WALL = 3


class Material(IntEnum):
    """Disc material ids."""

    SAND = 0
    CALCITE = 1


CLASS_NAMES: tuple[str, ...] = ("sand_sand", "sand_calcite", "calcite_calcite", "wall")


def contact_class(mat_a: npt.ArrayLike, mat_b: npt.ArrayLike) -> npt.NDArray[np.int8]:
    """Contact class id of disc pairs from their material ids (0 sand, 1 calcite); shape (n,)."""
    a = np.asarray(mat_a, dtype=np.int64)
    b = np.asarray(mat_b, dtype=np.int64)
    if np.any((a < 0) | (a > 1) | (b < 0) | (b > 1)):
        raise ValueError("material ids must be 0 (sand) or 1 (calcite)")
    return (a + b).astype(np.int8)


@dataclass(frozen=True, slots=True, kw_only=True)
class ClassParams:
    """Parameters of one contact class (Table 2 row).

    Attributes: ``emod`` E* = Ē* [Pa]; ``kratio`` κ* = κ̄* [1]; ``friction`` μ [1];
    ``pb_ten_mean``/``pb_ten_std`` and ``pb_coh_mean``/``pb_coh_std`` [Pa];
    ``radius_multiplier`` (low, high) of λ̄ [1].
    """

    name: str
    emod: float
    kratio: float
    friction: float
    pb_ten_mean: float
    pb_ten_std: float
    pb_coh_mean: float
    pb_coh_std: float
    radius_multiplier: tuple[float, float]

    @property
    def poisson(self) -> float:
        """Poisson's ratio from the stiffness ratio (eq 14)."""
        return poisson_from_kratio(self.kratio)


@dataclass(frozen=True, slots=True)
class MaterialTable:
    """The four contact classes, indexed by :class:`ContactClass`."""

    classes: tuple[ClassParams, ClassParams, ClassParams, ClassParams]

    def __getitem__(self, cls: int | str) -> ClassParams:
        if isinstance(cls, str):
            return self.classes[CLASS_NAMES.index(cls)]
        return self.classes[int(cls)]

    def column(self, field: str) -> FloatArray:
        """One parameter for all classes as a float64 array of shape (4,) (kernel input)."""
        return np.array([getattr(c, field) for c in self.classes], dtype=np.float64)


def _read_table(path: Path | None) -> dict[str, dict[str, object]]:
    if path is None:
        text = resources.files("mcsflow.data").joinpath("table2.toml").read_text("utf-8")
        src = "table2.toml"
    else:
        if not path.is_file():
            raise ConfigError(f"materials.table: no such file: {path}")
        text = path.read_text("utf-8")
        src = str(path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{src}: not valid TOML: {err}") from None


def _params_from_mapping(name: str, row: dict[str, object], src: str) -> ClassParams:
    fields = (
        "emod",
        "kratio",
        "friction",
        "pb_ten_mean",
        "pb_ten_std",
        "pb_coh_mean",
        "pb_coh_std",
    )
    try:
        values = {f: float(row[f]) for f in fields}  # type: ignore[arg-type]
        lo, hi = row["radius_multiplier"]  # type: ignore[misc]
    except KeyError as err:
        raise ConfigError(f"{src}: {name}.{err.args[0]}: missing") from None
    except (TypeError, ValueError):
        raise ConfigError(f"{src}: {name}: values must be numbers") from None
    if values["emod"] <= 0 or values["kratio"] <= 0:
        raise ConfigError(f"{src}: {name}: emod and kratio must be positive")
    return ClassParams(name=name, radius_multiplier=(float(lo), float(hi)), **values)


def load_table(path: str | Path | None = None) -> MaterialTable:
    """Read a Table 2 data file (default: the shipped one) into a :class:`MaterialTable`."""
    p = None if path is None or str(path) == "default" else Path(path)
    raw = _read_table(p)
    src = "table2.toml" if p is None else str(p)
    rows = []
    for name in CLASS_NAMES:
        if name not in raw:
            raise ConfigError(f"{src}: {name}: missing contact class")
        rows.append(_params_from_mapping(name, raw[name], src))  # type: ignore[arg-type]
    return MaterialTable(tuple(rows))  # type: ignore[arg-type]


def table_from_config(cfg: MaterialsConfig, base_dir: str | Path = ".") -> MaterialTable:
    """The Table 2 defaults (or ``cfg.table``) with the config's per-class overrides applied."""
    path = None
    if cfg.table != "default":
        path = Path(cfg.table)
        if not path.is_absolute():
            path = Path(base_dir) / path
    table = load_table(path)
    rows = []
    for name, row in zip(CLASS_NAMES, table.classes, strict=True):
        override = getattr(cfg, name).model_dump(exclude_none=True)
        rows.append(replace(row, **override) if override else row)
    return MaterialTable(tuple(rows))  # type: ignore[arg-type]


# --- deformability method ---------------------------------------------------------------------


def linear_kn(
    emod: npt.ArrayLike, r1: npt.ArrayLike, r2: npt.ArrayLike | None = None, thickness: float = 1.0
) -> FloatArray:
    """Linear normal stiffness k_n = A E* / L [N/m], A = 2 min(R1,R2) t, L = R1 + R2.

    With ``r2=None`` it is the disc-wall contact: A = 2 R t, L = R (so k_n = 2 t E*).
    Radii in m, E* in Pa; broadcasting shapes.
    """
    e = np.asarray(emod, dtype=np.float64)
    a1 = np.asarray(r1, dtype=np.float64)
    if r2 is None:
        return np.asarray(2.0 * a1 * thickness * e / a1)
    a2 = np.asarray(r2, dtype=np.float64)
    return np.asarray(2.0 * np.minimum(a1, a2) * thickness * e / (a1 + a2))


def linear_ks(kn: npt.ArrayLike, kratio: npt.ArrayLike) -> FloatArray:
    """Linear shear stiffness k_s = k_n / κ* [N/m]."""
    return np.asarray(np.asarray(kn, dtype=np.float64) / np.asarray(kratio, dtype=np.float64))


def bond_kn(emod: npt.ArrayLike, r1: npt.ArrayLike, r2: npt.ArrayLike) -> FloatArray:
    """Parallel-bond normal stiffness per unit area k̄_n = Ē* / (R1 + R2) [Pa/m]."""
    return np.asarray(
        np.asarray(emod, dtype=np.float64)
        / (np.asarray(r1, dtype=np.float64) + np.asarray(r2, dtype=np.float64))
    )


def bond_ks(kn_bar: npt.ArrayLike, kratio: npt.ArrayLike) -> FloatArray:
    """Parallel-bond shear stiffness per unit area k̄_s = k̄_n / κ̄* [Pa/m]."""
    return linear_ks(kn_bar, kratio)


def bond_section(
    lam: npt.ArrayLike, r1: npt.ArrayLike, r2: npt.ArrayLike, thickness: float = 1.0
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Bond radius R̄ = λ̄ min(R1, R2) [m], area Ā = 2 R̄ t [m^2], inertia Ī = (2/3) R̄^3 t [m^4]."""
    rb = np.asarray(lam, dtype=np.float64) * np.minimum(
        np.asarray(r1, dtype=np.float64), np.asarray(r2, dtype=np.float64)
    )
    return rb, 2.0 * rb * thickness, (2.0 / 3.0) * rb**3 * thickness


# --- eqs 14-16 -------------------------------------------------------------------------------


def poisson_from_kratio(kratio: float) -> float:
    """Eq 14: Poisson's ratio of a 2-D bonded assembly, ν = 0.14 + 0.20 ln(k_n/k_s)."""
    if kratio <= 0:
        raise ValueError("kratio must be positive")
    return 0.14 + 0.20 * math.log(kratio)


def kratio_from_poisson(nu: float) -> float:
    """Eq 14 inverted: k_n/k_s = exp((ν − 0.14) / 0.20)."""
    return math.exp((nu - 0.14) / 0.20)


def damping_from_quality(q: float) -> float:
    """Eq 15: local damping α = π / (2 Q_s)."""
    if q <= 0:
        raise ValueError("quality factor must be positive")
    return math.pi / (2.0 * q)


def quality_from_damping(alpha: float) -> float:
    """Eq 15: quality factor Q_s = π / (2 α)."""
    if alpha <= 0:
        raise ValueError("damping must be positive")
    return math.pi / (2.0 * alpha)


def shear_wave_speed(emod: float, nu: float, density: float) -> float:
    """Eq 16: V_s = sqrt(E / (2 (1 + ν) ρ)) [m/s], E in Pa, ρ in kg/m^3."""
    return math.sqrt(emod / (2.0 * (1.0 + nu) * density))
