"""Replace a whole group of a run store atomically (analysis outputs such as ``events``).

The new group is written as a complete Zarr group in a temporary folder next to the store
(outside the hierarchy, so no reader lists it), then moved into place with ``rename``. When the
group exists, the old folder is first renamed out of the store and deleted after the swap; a
reader that looks in the microseconds between the two renames finds no group and retries
(:func:`mcsflow.io.open_run` does). A failure before the swap leaves the old group untouched.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
import warnings
from pathlib import Path
from typing import Any

import xarray as xr
import zarr

from mcsflow.errors import InputFileError, RunError
from mcsflow.io.layout import is_hidden
from mcsflow.registry import apply_attrs, groups


def _temp_sibling(store: Path, name: str, kind: str) -> Path:
    tag = name.replace("/", ".")
    return store.parent / f".{store.name}.{tag}.{kind}-{uuid.uuid4().hex[:12]}"


def _has_consolidated(store: Path) -> bool:
    try:
        root = zarr.open_group(str(store), mode="r", use_consolidated=True)
    except (ValueError, FileNotFoundError, KeyError):
        return False
    return root.metadata.consolidated_metadata is not None


def consolidate(store: Path) -> None:
    """Write root consolidated metadata (zarr warns that v3 has no spec for it yet: expected)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Consolidated metadata", category=UserWarning)
        zarr.consolidate_metadata(str(store), zarr_format=3)


def reconsolidate_if_needed(store: Path) -> None:
    """Refresh root consolidated metadata if the store has it (after a hierarchy change)."""
    if _has_consolidated(store):
        consolidate(store)


def ensure_parents(store: Path, name: str) -> None:
    """Create the intermediate groups of ``name`` (e.g. ``snapshots`` for ``snapshots/A``)."""
    parts = name.split("/")[:-1]
    for i in range(len(parts)):
        zarr.open_group(str(store), path="/".join(parts[: i + 1]), mode="a", zarr_format=3)


def swap_in(store: Path, name: str, new_dir: Path) -> None:
    """Move the complete group folder ``new_dir`` to ``store/name``, replacing any old one."""
    target = store / name
    old: Path | None = None
    if target.exists():
        old = _temp_sibling(store, name, "old")
        os.rename(target, old)
    try:
        os.rename(new_dir, target)
    except OSError:
        if old is not None:  # put the old group back
            os.rename(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_group_atomic(
    path: str | Path,
    name: str,
    ds: xr.Dataset,
    *,
    encoding: dict[str, dict[str, Any]] | None = None,
    registry: bool = True,
) -> None:
    """Write ``ds`` as group ``name`` of the run store at ``path``, replacing it atomically.

    Parameters
    ----------
    path:
        The run store folder (must exist: created by :meth:`mcsflow.io.RunStore.create`).
    name:
        Group path, e.g. ``"events"`` or ``"analysis"``; nested names (``"snapshots/A"``) create
        missing parent groups. Names starting with ``_`` or ``.`` are reserved.
    ds:
        The dataset; written eagerly with ``to_zarr`` (Zarr v3, not consolidated).
    encoding:
        Optional per-variable encoding (``chunks``, ``shards``, ``compressors`` ...).
    registry:
        If the top-level group has a registry file (``data_schemas/variables/<group>.toml``),
        check every data variable against it (dims, dtype) and set ``units``/``long_name``
        (:func:`mcsflow.registry.apply_attrs`, strict). A mismatch raises ``ValueError``.

    A re-run (e.g. ``mcsflow analyse`` with other window rules) replaces the whole group; readers
    see either the old or the new group, never a mix. If the root has consolidated metadata
    (a finished run), it is refreshed.

    Raises
    ------
    InputFileError
        ``path`` is not a run store, or ``name`` is reserved.
    RunError
        An I/O error while writing (the old group, if any, is left as it was).
    """
    store = Path(path)
    if not (store / "zarr.json").is_file():
        raise InputFileError(f"{store}: not a Zarr v3 run store (no zarr.json)")
    parts = name.strip("/").split("/")
    if not name or any(not part or is_hidden(part) for part in parts):
        raise InputFileError(f"{store}: group name {name!r} is empty or reserved")
    name = "/".join(parts)
    top = parts[0]
    if registry and top in groups():
        ds = apply_attrs(ds, top, strict=True)
    tmp = _temp_sibling(store, name, "tmp")
    try:
        ds.to_zarr(str(tmp), mode="w-", zarr_format=3, consolidated=False, encoding=encoding or {})
        ensure_parents(store, name)
        swap_in(store, name, tmp)
        reconsolidate_if_needed(store)
    except OSError as err:
        raise RunError(f"{store}: cannot write group {name!r}: {err.strerror or err}") from None
    finally:
        if tmp.exists():
            with contextlib.suppress(OSError):
                shutil.rmtree(tmp)
