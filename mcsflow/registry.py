"""The variable registry: name, dims, dtype, units and long_name of every stored variable.

One TOML file per store group in ``data_schemas/variables/<group>.toml``::

    [variables.step]
    dims = ["crack"]
    dtype = "int64"
    units = "1"
    long_name = "step at which the bond broke"
    # optional: flag_values = [1, 2], flag_meanings = "tension shear", fill_value = -1

Writers take attrs from here (``apply_attrs``) so that units and names live in one place
(the xclim ``variables.yml`` idea). The folder ``data_schemas/`` ships inside the wheel as
``mcsflow/_data_schemas``; in a source checkout it is the top-level folder.
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import xarray as xr


def schema_dir() -> Path:
    """Folder of the JSON Schemas and the variable registry."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "_data_schemas", here.parent / "data_schemas"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("data_schemas folder not found (broken installation)")


@dataclass(frozen=True, slots=True)
class VarSpec:
    """Registry entry of one variable."""

    name: str
    dims: tuple[str, ...]
    dtype: str
    units: str
    long_name: str
    extra: tuple[tuple[str, Any], ...] = ()

    def attrs(self) -> dict[str, Any]:
        """Attributes to attach to the stored variable (units, long_name, flags ...)."""
        out: dict[str, Any] = {"units": self.units, "long_name": self.long_name}
        out.update(dict(self.extra))
        return out


@functools.cache
def group_specs(group: str) -> dict[str, VarSpec]:
    """All registry entries of a store group, by variable name."""
    path = schema_dir() / "variables" / f"{group}.toml"
    if not path.is_file():
        raise KeyError(f"no registry file for group {group!r}: {path}")
    raw = tomllib.loads(path.read_text("utf-8"))
    out: dict[str, VarSpec] = {}
    for name, entry in raw.get("variables", {}).items():
        rest = {k: v for k, v in entry.items() if k not in {"dims", "dtype", "units", "long_name"}}
        out[name] = VarSpec(
            name=name,
            dims=tuple(entry["dims"]),
            dtype=str(entry["dtype"]),
            units=str(entry["units"]),
            long_name=str(entry["long_name"]),
            extra=tuple(sorted(rest.items())),
        )
    return out


def groups() -> list[str]:
    """Names of all groups that have a registry file."""
    return sorted(p.stem for p in (schema_dir() / "variables").glob("*.toml"))


def apply_attrs(ds: xr.Dataset, group: str, *, strict: bool = True) -> xr.Dataset:
    """Return ``ds`` with registry attrs on every variable and coordinate.

    With ``strict`` every data variable must be registered with matching dims and dtype;
    a mismatch raises ``ValueError`` naming the group and variable.
    """
    specs = group_specs(group)
    ds = ds.copy()
    for name in list(ds.variables):
        spec = specs.get(str(name))
        if spec is None:
            if strict and name in ds.data_vars:
                raise ValueError(f"{group}.{name}: not in the variable registry")
            continue
        var = ds[name]
        if strict and tuple(str(d) for d in var.dims) != spec.dims:
            raise ValueError(f"{group}.{name}: dims {var.dims} differ from registry {spec.dims}")
        if strict and var.dtype != np.dtype(spec.dtype):
            raise ValueError(f"{group}.{name}: dtype {var.dtype} differs from {spec.dtype}")
        ds[name].attrs.update(spec.attrs())
    return ds
