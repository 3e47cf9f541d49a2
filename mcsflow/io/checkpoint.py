"""Checkpoints inside the run store: engine state arrays + every writer's high-water mark.

Layout: a Zarr group ``_checkpoint`` whose attr ``current`` names the last good checkpoint, a
subgroup ``c<seq>`` holding one array per engine-state entry (lossless, bit for bit) and attrs
``step``, ``marks`` (committed rows per appendable group), ``snapshots`` (points taken so far),
``extra`` (JSON text from the run layer) and ``done``. A new checkpoint is written completely,
then ``current`` is switched (one atomic file replace), then older ones are deleted: a crash at
any moment leaves the previous good checkpoint in force.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from mcsflow.io.layout import CHECKPOINT_GROUP

#: Engine-state arrays larger than this are split into chunks of about this size (bytes).
CHUNK_BYTES = 32 * 2**20


@dataclass(frozen=True)
class Checkpoint:
    """A loaded checkpoint.

    Attributes
    ----------
    step:
        Engine step at which the state was saved.
    state:
        Engine state arrays, exactly as handed to :meth:`RunStore.checkpoint`.
    extra:
        JSON-compatible dict from the run layer (e.g. probe values, stop-rule state, peak).
    marks:
        Committed rows per appendable group at the checkpoint (``{"cracks": 12, ...}``).
    snapshots:
        Snapshot points taken before the checkpoint.
    """

    step: int
    state: dict[str, np.ndarray]
    extra: dict[str, Any] = field(default_factory=dict)
    marks: dict[str, int] = field(default_factory=dict)
    snapshots: tuple[str, ...] = ()


def _chunks(arr: np.ndarray) -> tuple[int, ...]:
    if arr.ndim == 0 or arr.nbytes <= CHUNK_BYTES or arr.shape[0] == 0:
        return tuple(max(1, s) for s in arr.shape)
    row_bytes = max(1, arr.nbytes // arr.shape[0])
    rows = max(1, CHUNK_BYTES // row_bytes)
    return (rows, *(max(1, s) for s in arr.shape[1:]))


def _check_key(key: str) -> None:
    if not key or "/" in key or key.startswith("__") or key == "zarr.json":
        raise ValueError(f"engine state key {key!r} is not a valid array name")


def save_checkpoint(
    store: Path,
    *,
    step: int,
    state: Mapping[str, np.ndarray],
    extra: Mapping[str, Any],
    marks: Mapping[str, int],
    snapshots: tuple[str, ...],
) -> None:
    """Write a new checkpoint group, switch ``current`` to it, delete the older ones."""
    for key, arr in state.items():
        _check_key(key)
        if not isinstance(arr, np.ndarray):
            raise TypeError(
                f"engine state {key!r}: expected a numpy array, got {type(arr).__name__}"
            )
        if arr.dtype.kind not in "biuf":
            raise TypeError(
                f"engine state {key!r}: dtype {arr.dtype} not storable (bool/int/float)"
            )
    extra_text = json.dumps(dict(extra), sort_keys=True)
    root = zarr.open_group(str(store), path=CHECKPOINT_GROUP, mode="a", zarr_format=3)
    seq = int(root.attrs.get("seq", 0)) + 1
    name = f"c{seq:08d}"
    ck = root.create_group(name, overwrite=True)
    for key, arr in state.items():
        data = np.ascontiguousarray(arr)
        scalar = np.ndim(arr) == 0
        if scalar:  # zarr needs at least one dimension: keep 0-d as (1,) and mark it
            data = data.reshape(1)
        a = ck.create_array(
            key,
            shape=data.shape,
            dtype=data.dtype,
            chunks=_chunks(data),
            dimension_names=[f"{key}_{d}" for d in range(data.ndim)],
            fill_value=0,
            attributes={"scalar": scalar},
        )
        if data.size:
            a[...] = data
    ck.attrs.update(
        {
            "step": int(step),
            "marks": {k: int(v) for k, v in marks.items()},
            "snapshots": list(snapshots),
            "extra": extra_text,
            "done": True,
        }
    )
    root.attrs.update({"current": name, "seq": seq})  # the atomic switch
    for old, _ in list(root.groups()):
        if old != name:
            shutil.rmtree(store / CHECKPOINT_GROUP / old, ignore_errors=True)


def load_checkpoint(store: Path) -> Checkpoint | None:
    """The last good checkpoint of a store, or ``None`` if there is none."""
    if not (store / CHECKPOINT_GROUP / "zarr.json").is_file():
        return None
    root = zarr.open_group(str(store), path=CHECKPOINT_GROUP, mode="r", use_consolidated=False)
    name = root.attrs.get("current")
    if not name:
        return None
    ck = root[str(name)]
    assert isinstance(ck, zarr.Group)
    if not ck.attrs.get("done"):
        return None
    state: dict[str, np.ndarray] = {}
    for key, arr in ck.arrays():
        data = np.asarray(arr[...])
        state[key] = data.reshape(()) if arr.attrs.get("scalar") else data
    attrs = ck.attrs
    return Checkpoint(
        step=int(attrs["step"]),  # type: ignore[arg-type]
        state=state,
        extra=json.loads(str(attrs["extra"])),
        marks={k: int(v) for k, v in dict(attrs["marks"]).items()},  # type: ignore[arg-type]
        snapshots=tuple(str(s) for s in attrs["snapshots"]),  # type: ignore[union-attr]
    )


def remove_checkpoints(store: Path) -> None:
    """Delete the checkpoint group (after a complete run)."""
    shutil.rmtree(store / CHECKPOINT_GROUP, ignore_errors=True)


def remove_stale(store: Path) -> None:
    """Delete checkpoint subgroups other than ``current`` (left by a crash mid-checkpoint)."""
    if not (store / CHECKPOINT_GROUP / "zarr.json").is_file():
        return
    root = zarr.open_group(str(store), path=CHECKPOINT_GROUP, mode="r", use_consolidated=False)
    current = root.attrs.get("current")
    for child in (store / CHECKPOINT_GROUP).iterdir():
        if child.is_dir() and child.name != current:
            shutil.rmtree(child, ignore_errors=True)
