"""Readers of a run store, safe while a writer appends from another process.

A group that grows (``history``, ``cracks``, ``ae_taps``) carries the attribute
``committed_rows``, written last after every flush; rows beyond it may belong to a flush in
progress and are never shown. Arrays of a group are resized one at a time, so for a moment
they may differ in length: xarray then raises ``ValueError`` ("conflicting sizes"); the readers
retry a few times and, if the lengths still differ (a writer killed mid-flush), open the
variables one by one, each sliced to the commit.
"""

from __future__ import annotations

import functools
import json
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, ParamSpec, TypeVar

import xarray as xr
import zarr

from mcsflow.errors import InputFileError
from mcsflow.io.layout import COMMITTED, is_hidden
from mcsflow.registry import group_specs, groups

P = ParamSpec("P")
R = TypeVar("R")

RETRIES = 40
RETRY_WAIT_S = 0.025


def _quiet(fn: Callable[P, R]) -> Callable[P, R]:
    """Ignore Zarr's warning about a writer's ``*.partial`` temp file seen while listing.

    Zarr writes each metadata file as ``zarr.<uuid>.partial`` and renames it; a reader that
    lists the group at that moment sees the temp name and warns. It is harmless here.
    """

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Object at .* is not recognized")
            return fn(*args, **kwargs)

    return wrapper


def _check_store(path: str | Path) -> Path:
    p = Path(path)
    if not (p / "zarr.json").is_file():
        raise InputFileError(f"{p}: not a Zarr v3 run store (no zarr.json)")
    return p


def _group(path: Path, name: str) -> zarr.Group:
    try:
        return zarr.open_group(str(path), path=name, mode="r", use_consolidated=False)
    except (FileNotFoundError, KeyError) as err:
        raise InputFileError(f"{path}: no group {name!r} in the store") from err


def committed_rows(path: str | Path, name: str) -> int | None:
    """Committed row count of group ``name`` (``None`` for a group that does not grow)."""
    value = _group(_check_store(path), name).attrs.get(COMMITTED)
    return None if value is None else int(value)


def _row_dim(group: zarr.Group) -> str | None:
    dim = group.attrs.get("row_dim")
    return None if dim is None else str(dim)


def _read_chunks(group: zarr.Group, row_dim: str | None) -> dict[str, int]:
    """Dask chunks per row dim: whole shards where the group is sharded (fewer tasks)."""
    rows = group.attrs.get("read_rows")
    if row_dim is None or rows is None:
        return {}
    return {row_dim: int(rows)}


def _is_size_conflict(err: ValueError) -> bool:
    return "conflicting sizes" in str(err) or "conflicting" in str(err).lower()


def _ordered(ds: xr.Dataset, name: str) -> xr.Dataset:
    """Variables in registry order (Zarr lists them in no fixed order), the rest sorted."""
    top = name.split("/")[0]
    specs = group_specs(top) if top in groups() else {}
    first = [v for v in specs if v in ds.data_vars]
    rest = sorted(str(v) for v in ds.data_vars if v not in specs)
    return ds[first + rest]


def _open_by_variable(path: Path, name: str, row_dim: str, rows: int, chunks: Any) -> xr.Dataset:
    """Fallback: open each array alone (no size conflict possible), slice to the commit, merge."""
    group = _group(path, name)
    names = sorted(k for k, _ in group.arrays())
    parts = []
    for var in names:
        others = [v for v in names if v != var]
        ds = xr.open_zarr(
            str(path), group=name, consolidated=False, chunks=chunks, drop_variables=others
        )
        if row_dim in ds.dims:
            ds = ds.isel({row_dim: slice(0, rows)})
        parts.append(ds)
    merged = xr.merge(parts, combine_attrs="override", compat="no_conflicts", join="exact")
    merged.attrs = dict(group.attrs)
    return merged


@_quiet
def open_group(
    path: str | Path,
    name: str,
    *,
    chunks: dict[str, int] | None = None,
    retries: int = RETRIES,
) -> xr.Dataset:
    """Open one group of a run store as a lazy (dask-backed) :class:`xarray.Dataset`.

    Parameters
    ----------
    path:
        The run store folder (``run.zarr``).
    name:
        Group path inside the store, e.g. ``"cracks"`` or ``"snapshots/peak"``.
    chunks:
        Dask chunks per dimension; default: the stored chunks (whole shards for sharded groups).
    retries:
        How often to retry when the group's arrays momentarily differ in length.

    Returns
    -------
    The group's variables (with registry attrs ``units``, ``long_name``) and group attrs. An
    appendable group is sliced to its ``committed_rows`` along its row dimension, so a reader
    never sees a half-written flush. Works while a writer appends from another process.

    Raises
    ------
    InputFileError
        The path is not a run store, or it has no such group.
    """
    p = _check_store(path)
    last: Exception | None = None
    for attempt in range(max(1, retries)):
        try:
            group = _group(p, name)
            rows = group.attrs.get(COMMITTED)
            row_dim = _row_dim(group)
            use_chunks: Any = chunks if chunks is not None else _read_chunks(group, row_dim)
            ds = xr.open_zarr(str(p), group=name, consolidated=False, chunks=use_chunks)
            if rows is not None and row_dim is not None:
                if ds.sizes.get(row_dim, 0) < int(rows):
                    raise ValueError("conflicting sizes: arrays shorter than the commit")
                ds = ds.isel({row_dim: slice(0, int(rows))})
            return _ordered(ds, name)
        except ValueError as err:
            if not _is_size_conflict(err):
                raise
            last = err
        except (FileNotFoundError, KeyError) as err:  # group swapped by write_group_atomic
            last = err
        time.sleep(RETRY_WAIT_S * min(attempt + 1, 8))
    group = _group(p, name)
    rows = group.attrs.get(COMMITTED)
    row_dim = _row_dim(group)
    if rows is None or row_dim is None:
        raise InputFileError(f"{p}: group {name!r} cannot be opened: {last}")
    use_chunks = chunks if chunks is not None else _read_chunks(group, row_dim)
    return _ordered(_open_by_variable(p, name, row_dim, int(rows), use_chunks), name)


def _walk(group: zarr.Group, prefix: str) -> list[str]:
    out: list[str] = []
    for key, sub in sorted(group.groups()):
        if is_hidden(key):
            continue
        full = f"{prefix}/{key}" if prefix else key
        out.append(full)
        out.extend(_walk(sub, full))
    return out


@_quiet
def list_groups(path: str | Path) -> list[str]:
    """All data groups of a store (nested ones as ``"snapshots/A"``), machinery excluded."""
    p = _check_store(path)
    root = zarr.open_group(str(p), mode="r", use_consolidated=False)
    return _walk(root, "")


def root_attrs(path: str | Path) -> dict[str, Any]:
    """Root attributes of a store (``config`` and ``package_versions`` stay JSON text)."""
    p = _check_store(path)
    return dict(zarr.open_group(str(p), mode="r", use_consolidated=False).attrs)


@_quiet
def open_run(
    path: str | Path,
    *,
    chunks: dict[str, int] | None = None,
    retries: int = RETRIES,
) -> xr.DataTree:
    """Open a whole run store as an :class:`xarray.DataTree`, live-safe.

    The tree has the root attrs (``mcsflow_schema_version``, ``config``, ``seed``, ``complete``
    ...) and one node per group (``specimen``, ``history``, ``cracks``, ``ae_taps``,
    ``snapshots/<point>``, ``events`` ...). Appendable groups are sliced to what is committed
    (see :func:`open_group`); the checkpoint group is hidden. Data stay lazy (dask).

    ``config`` is JSON text; ``json.loads(tree.attrs["config"])`` gives the study dict.
    Works while a writer appends from another process; retries on transient conflicts.
    """
    p = _check_store(path)
    last: Exception | None = None
    for attempt in range(max(1, retries)):
        try:
            nodes: dict[str, xr.Dataset] = {"/": xr.Dataset(attrs=root_attrs(p))}
            for name in list_groups(p):
                group = _group(p, name)
                if any(True for _ in group.array_keys()):
                    nodes[f"/{name}"] = open_group(p, name, chunks=chunks, retries=retries)
                else:
                    nodes[f"/{name}"] = xr.Dataset(attrs=dict(group.attrs))
            return xr.DataTree.from_dict(nodes)
        except InputFileError as err:  # a group vanished between listing and opening (swap)
            last = err
            time.sleep(RETRY_WAIT_S * min(attempt + 1, 8))
    raise InputFileError(f"{p}: cannot open run store: {last}")


def run_config(path: str | Path) -> dict[str, Any]:
    """The study configuration stored in the root attrs, as a dict."""
    text = root_attrs(path).get("config")
    if not isinstance(text, str):
        raise InputFileError(f"{path}: root attr 'config' missing")
    out: dict[str, Any] = json.loads(text)
    return out
