"""Tiny adapter between the AE analysis and the run store (``docs/store-layout.md``).

Uses ``mcsflow.io.open_group`` / ``mcsflow.io.write_group_atomic`` when the store layer provides
them, and otherwise reads with ``xarray.open_zarr(..., zarr_format=3, consolidated=False)``
(trimmed to the group attr ``committed_rows``) and replaces a group by writing it beside the
store and renaming it into place.
"""

from __future__ import annotations

import os
import shutil
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from mcsflow.errors import InputFileError

ROW_DIMS = ("crack", "tap", "sample", "event", "member")


def _io_attr(name: str) -> Any:
    try:
        import mcsflow.io as io
    except ImportError:
        return None
    return getattr(io, name, None)


def check_store(path: str | os.PathLike[str]) -> Path:
    """The store path, or a one-line :class:`InputFileError` if it is not a Zarr store."""
    p = Path(path)
    if not (p / "zarr.json").is_file():
        raise InputFileError(f"{p}: not a Zarr v3 run store (no zarr.json)")
    return p


def open_group(path: str | os.PathLike[str], name: str) -> xr.Dataset:
    """One group of a run store as a lazily indexed Dataset, trimmed to its committed rows."""
    p = check_store(path)
    if not (p / name / "zarr.json").is_file():
        raise InputFileError(f"{p}: the run store has no {name!r} group")
    fn = _io_attr("open_group")
    if fn is not None:
        return fn(p, name)
    ds = xr.open_zarr(p, group=name, zarr_format=3, consolidated=False, chunks=None)
    n = ds.attrs.get("committed_rows")
    if n is not None:
        ds = ds.isel({d: slice(0, int(n)) for d in ds.dims if d in ROW_DIMS})
    return ds


def read_rows(
    path: str | os.PathLike[str], group: str, names: list[str], ranges: list[tuple[int, int]]
) -> dict[str, np.ndarray]:
    """Rows of 1-D variables of a group for half-open ``ranges`` (concatenated), read directly
    with zarr (no dask graph per slice).  Callers pass ranges inside the committed rows.
    """
    import zarr

    grp = zarr.open_group(str(check_store(path)), mode="r", zarr_format=3).get(group)
    if grp is None:
        raise InputFileError(f"{path}: the run store has no {group!r} group")
    out: dict[str, np.ndarray] = {}
    for v in names:
        arr = grp.get(v)
        if arr is None:
            raise InputFileError(f"{path}: group {group!r} lacks variable {v!r}")
        parts = [np.asarray(arr[a:b]) for a, b in ranges]
        out[v] = np.concatenate(parts) if parts else np.asarray(arr[0:0])
    return out


def write_group_atomic(path: str | os.PathLike[str], name: str, ds: xr.Dataset) -> None:
    """Replace (or create) the analysis group ``name`` of the store with ``ds``.

    Readers see either the old group or the complete new one: the new group is written to a
    hidden folder beside the store, then swapped in by two renames on the same filesystem.
    """
    fn = _io_attr("write_group_atomic")
    if fn is not None:
        fn(path, name, ds)
        return
    p = check_store(path)
    tag = uuid.uuid4().hex[:12]
    tmp = p.parent / f".{p.name}.{name}.new-{tag}"
    old = p.parent / f".{p.name}.{name}.old-{tag}"
    ds.to_zarr(tmp, mode="w", zarr_format=3, consolidated=False)
    target = p / name
    try:
        if target.exists():
            os.replace(target, old)
        os.replace(tmp, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.rmtree(old, ignore_errors=True)
    _reconsolidate_if_needed(p)


def _reconsolidate_if_needed(p: Path) -> None:
    """A store whose root carries consolidated metadata gets it refreshed (else it goes stale)."""
    import json

    import zarr

    meta = json.loads((p / "zarr.json").read_text("utf-8"))
    if meta.get("consolidated_metadata"):
        zarr.consolidate_metadata(str(p), zarr_format=3)
