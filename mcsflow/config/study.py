"""The study: one TOML file composed of validated sections."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError

from mcsflow.config.ae import AEConfig
from mcsflow.config.base import Section
from mcsflow.config.composition import CompositionConfig
from mcsflow.config.engine import EngineConfig
from mcsflow.config.geometry import GeometryConfig
from mcsflow.config.loading import LoadingConfig
from mcsflow.config.materials import MaterialsConfig
from mcsflow.config.output import OutputConfig
from mcsflow.config.specimen import BondingConfig, CalciteConfig, PackingConfig, SandConfig
from mcsflow.errors import ConfigError


class StudyInfo(Section):
    """Name and seed of the study."""

    name: str = Field("unnamed study", description="human-readable study name")
    seed: int = Field(12345, ge=0, description="seed of every random draw (numpy Generator) [1]")
    perturbation: int = Field(
        0,
        ge=0,
        description=(
            "loading path of the specimen: 0 runs it as built; k >= 1 first moves one sand disc, "
            "drawn with the seed and k, by perturbation_size in a drawn direction (another draw "
            "of the same specimen's failure, mcsflow.specimen.perturb) [1]"
        ),
    )
    perturbation_size: float = Field(
        1e-15,
        gt=0.0,
        le=1e-9,
        description="how far a path k >= 1 moves its disc, at most 1 nm (below any overlap) [m]",
    )


class Study(Section):
    """A complete study: composition -> specimen -> engine -> loading -> output -> AE."""

    study: StudyInfo = Field(default_factory=StudyInfo)
    composition: CompositionConfig = Field(default_factory=CompositionConfig)
    geometry: GeometryConfig = Field(default_factory=GeometryConfig)
    sand: SandConfig = Field(default_factory=SandConfig)
    calcite: CalciteConfig = Field(default_factory=CalciteConfig)
    materials: MaterialsConfig = Field(default_factory=MaterialsConfig)
    bonding: BondingConfig = Field(default_factory=BondingConfig)
    packing: PackingConfig = Field(default_factory=PackingConfig)
    engine: EngineConfig = Field(default_factory=EngineConfig)
    loading: LoadingConfig = Field(default_factory=LoadingConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)
    ae: AEConfig = Field(default_factory=AEConfig)

    base_dir: str = Field(
        ".",
        description="folder that relative paths in the study resolve against (set by the loader)",
    )

    def resolve_path(self, value: str) -> Path:
        """Resolve a path from the study file against :attr:`base_dir`."""
        p = Path(value).expanduser()
        return p if p.is_absolute() else Path(self.base_dir) / p

    def with_overrides(self, **changes: Any) -> Study:
        """Return a validated copy with dotted-key overrides, e.g. ``{"geometry.scale": 0.1}``.

        ``None`` values are skipped (an option the user did not give), so CLI commands can pass
        their optional flags straight through.
        """
        changes = {k: v for k, v in changes.items() if v is not None}
        if not changes:
            return self
        data = self.model_dump(mode="json")
        for dotted, value in changes.items():
            node = data
            *parents, leaf = dotted.split(".")
            for key in parents:
                node = node[key]
            node[leaf] = value
        return study_from_dict(data, source="override")

    def to_json(self) -> str:
        """The full resolved config as JSON (stored in run-store root attrs)."""
        return json.dumps(self.model_dump(mode="json"), sort_keys=True)


def format_validation_error(err: ValidationError, source: str) -> str:
    """One line: ``source: key.path: reason`` (plus a count of further problems)."""
    errors = err.errors()
    first = errors[0]
    loc = ".".join(str(p) for p in first["loc"]) or "<root>"
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    msg = msg.removeprefix("Value error, ")
    more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
    return f"{source}: {loc}: {msg}" + (more if len(errors) > 1 else "")


def study_from_dict(data: dict[str, Any], source: str = "<dict>") -> Study:
    """Validate a nested mapping into a :class:`Study`, raising :class:`ConfigError`."""
    try:
        return Study.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(err, source)) from None


def load_study(path: str | Path) -> Study:
    """Load and validate a study TOML file; errors name the file, the key path and the reason."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such study file")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{p}: not valid TOML: {err}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text file") from None
    if "base_dir" in data:
        raise ConfigError(f"{p}: base_dir: set by the loader, not by the file")
    data["base_dir"] = str(p.resolve().parent)
    return study_from_dict(data, source=str(p))
