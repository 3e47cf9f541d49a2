"""Check a run store against the group JSON Schemas and the registry."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

import jsonschema
import zarr

from mcsflow.errors import InputFileError
from mcsflow.io.layout import APPENDABLE, COMMITTED, SNAPSHOTS, layout_major
from mcsflow.io.readers import list_groups
from mcsflow.registry import schema_dir


@functools.cache
def _validator(name: str) -> jsonschema.Draft202012Validator | None:
    p = schema_dir() / f"{name}.schema.json"
    if not p.is_file():
        return None
    schema = json.loads(p.read_text("utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _json_attrs(attrs: Any) -> dict[str, Any]:
    return {str(k): v for k, v in dict(attrs).items() if k != "_FillValue"}


def render_group(path: str | Path, name: str) -> dict[str, Any]:
    """A group's metadata as JSON: group attrs and per variable dims, dtype, shape, attrs."""
    group = zarr.open_group(str(path), path=name, mode="r", use_consolidated=False)
    variables: dict[str, Any] = {}
    for key, arr in group.arrays():
        dims = arr.metadata.dimension_names  # type: ignore[union-attr]
        variables[key] = {
            "dims": list(dims) if dims is not None else [],
            "dtype": str(arr.dtype),
            "shape": list(arr.shape),
            "attrs": _json_attrs(arr.attrs),
        }
    return {"group": name, "attrs": _json_attrs(group.attrs), "variables": variables}


def _schema_name(group: str) -> str | None:
    parts = group.split("/")
    if parts[0] == SNAPSHOTS:
        return SNAPSHOTS if len(parts) == 2 else None
    return parts[0] if len(parts) == 1 else None


def _errors(
    validator: jsonschema.Draft202012Validator, doc: dict[str, Any], where: str
) -> list[str]:
    out = []
    for err in sorted(validator.iter_errors(doc), key=lambda e: list(e.absolute_path)):
        loc = "/".join(str(p) for p in err.absolute_path) or "<group>"
        out.append(f"{where}: {loc}: {err.message}")
    return out


def _consistency(doc: dict[str, Any], name: str, complete: bool) -> list[str]:
    out: list[str] = []
    rows = doc["attrs"].get(COMMITTED)
    if rows is None:
        return [f"{name}: attrs: {COMMITTED} missing"]
    for var, meta in doc["variables"].items():
        n = meta["shape"][0] if meta["shape"] else 0
        if n < rows:
            out.append(f"{name}: {var}: {n} rows, fewer than {COMMITTED}={rows}")
        elif complete and n != rows:
            out.append(f"{name}: {var}: {n} rows in a complete store, {COMMITTED}={rows}")
    return out


def validate_store(path: str | Path, *, strict: bool = True) -> list[str]:
    """Validate every group of a run store that has a schema in ``data_schemas/``.

    Checks the root attrs (``run.schema.json``), each group's rendered metadata
    (:func:`render_group`) against ``<group>.schema.json`` (``snapshots.schema.json`` for each
    ``snapshots/<point>``), and for appendable groups that every array holds at least
    ``committed_rows`` rows (exactly, once the run is complete). Groups without a schema file
    (e.g. one a later version adds) are not checked.

    Returns the list of problems (one line each); with ``strict`` a non-empty list raises
    :class:`InputFileError` naming the first problem.
    """
    p = Path(path)
    if not (p / "zarr.json").is_file():
        raise InputFileError(f"{p}: not a Zarr v3 run store (no zarr.json)")
    problems: list[str] = []
    root_attrs = _json_attrs(zarr.open_group(str(p), mode="r", use_consolidated=False).attrs)
    run_validator = _validator("run")
    if run_validator is not None:
        problems += _errors(run_validator, {"group": "/", "attrs": root_attrs}, "/")
    complete = bool(root_attrs.get("complete", False))
    present = set(list_groups(p))
    major = layout_major(root_attrs.get("mcsflow_schema_version"))
    for name in APPENDABLE:
        if name == "ae_body_taps" and major is not None and major < 3:
            continue  # older layouts have per-contact taps only
        if name not in present:
            problems.append(f"{name}: group missing")
    for name in sorted(present):
        schema = _schema_name(name)
        validator = _validator(schema) if schema else None
        if validator is None:
            continue
        doc = render_group(p, name)
        problems += _errors(validator, doc, name)
        if name in APPENDABLE:
            problems += _consistency(doc, name, complete)
    if strict and problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise InputFileError(f"{p}: store does not validate: {problems[0]}{more}")
    return problems
