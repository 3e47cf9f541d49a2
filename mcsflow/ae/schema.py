"""Validation of an ``events`` group against ``data_schemas/events.schema.json``.

The schema describes a group as ``{"attrs": {...}, "variables": {name: {"dims": [...],
"dtype": "...", "attrs": {"units": ..., "long_name": ...}}}}``; :func:`describe_group` builds
that description from an xarray Dataset.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import xarray as xr

from mcsflow.registry import schema_dir


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def describe_group(ds: xr.Dataset) -> dict[str, Any]:
    """JSON-able description of a Dataset: attrs and each variable's dims, dtype and attrs."""
    return {
        "attrs": {str(k): _plain(v) for k, v in ds.attrs.items()},
        "variables": {
            str(name): {
                "dims": [str(d) for d in var.dims],
                "dtype": str(var.dtype),
                "attrs": {str(k): _plain(v) for k, v in var.attrs.items()},
            }
            for name, var in ds.variables.items()
        },
    }


def events_schema() -> dict[str, Any]:
    """The JSON Schema of the ``events`` group."""
    return json.loads((schema_dir() / "events.schema.json").read_text("utf-8"))


def validate_events(ds: xr.Dataset) -> None:
    """Raise ``jsonschema.ValidationError`` if ``ds`` does not match the ``events`` schema."""
    import jsonschema

    jsonschema.validate(describe_group(ds), events_schema())
