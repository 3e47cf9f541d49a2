"""The micro-parameters a calibration varies, as factors on a study's contact-class table.

Two scalings keep the ratios of Table 2 between contact classes:

- ``stiffness``: every effective modulus E* = Ē* (the three bonded classes and the disc-wall
  class) times one factor;
- ``strength``: every parallel-bond strength (tensile and cohesion, mean and standard deviation,
  the three bonded classes) times one factor.

Any other numeric study key (dotted, e.g. ``bonding.gap_ratio`` or
``materials.sand_sand.kratio``) can be varied directly as a *shape* parameter.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from mcsflow.config.study import Study
from mcsflow.errors import ConfigError
from mcsflow.materials import CLASS_NAMES, table_from_config

SCALINGS: tuple[str, ...] = ("stiffness", "strength")
BONDED: tuple[str, ...] = ("sand_sand", "sand_calcite", "calcite_calcite")
STRENGTH_FIELDS: tuple[str, ...] = ("pb_ten_mean", "pb_ten_std", "pb_coh_mean", "pb_coh_std")


# a frozen record with one method: alike in shape only to e.g. specimen/morphology.py's
@dataclass(frozen=True, slots=True)
class ShapeParameter:
    """A study key searched directly within bounds (``--vary KEY=LO:HI``)."""

    key: str
    low: float
    high: float

    @classmethod
    def parse(cls, text: str) -> ShapeParameter:
        """``KEY=LO:HI`` -> :class:`ShapeParameter`; one-line :class:`ConfigError` otherwise."""
        key, sep, rng = text.partition("=")
        lo, sep2, hi = rng.partition(":")
        try:
            low, high = float(lo), float(hi)
        except ValueError:
            low = high = float("nan")
        if not (sep and sep2 and key.strip()) or not low < high:
            raise ConfigError(f"--vary {text}: expected KEY=LOW:HIGH with LOW < HIGH")
        return cls(key.strip(), low, high)


def scaled_overrides(study: Study, factors: Mapping[str, float]) -> dict[str, float]:
    """Dotted-key overrides that apply the ``stiffness``/``strength`` factors to ``study``.

    The base values are the study's own table (its ``materials.table`` and per-class
    overrides), so the factors compose with whatever the study already sets.
    """
    unknown = set(factors) - set(SCALINGS)
    if unknown:
        raise ConfigError(f"unknown scaling {sorted(unknown)}; known: {', '.join(SCALINGS)}")
    table = table_from_config(study.materials, study.base_dir)
    out: dict[str, float] = {}
    s_e = float(factors.get("stiffness", 1.0))
    s_s = float(factors.get("strength", 1.0))
    for name, row in zip(CLASS_NAMES, table.classes, strict=True):
        out[f"materials.{name}.emod"] = row.emod * s_e
        if name in BONDED:
            for f in STRENGTH_FIELDS:
                out[f"materials.{name}.{f}"] = getattr(row, f) * s_s
    return out


def apply_parameters(
    study: Study, factors: Mapping[str, float], shape: Mapping[str, float] | None = None
) -> Study:
    """The study with the scalings and the shape parameters applied (validated)."""
    changes: dict[str, Any] = {}
    for key, value in (shape or {}).items():
        changes[key] = value
    try:
        varied = study.with_overrides(**changes) if changes else study
    except KeyError as err:
        raise ConfigError(f"--vary {err.args[0]}: no such study key") from None
    return varied.with_overrides(**scaled_overrides(varied, factors))


def study_value(study: Study, key: str) -> float:
    """The current numeric value of a dotted study key (shape parameters)."""
    node: Any = study.model_dump(mode="json")
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError(f"--vary {key}: no such study key")
        node = node[part]
    if node is None and key.startswith("materials."):
        _, cls, field = key.split(".", 2)
        table = table_from_config(study.materials, study.base_dir)
        return float(getattr(table[cls], field))
    if not isinstance(node, int | float) or isinstance(node, bool):
        raise ConfigError(f"--vary {key}: not a number ({node!r})")
    return float(node)
