"""Where a run store stands: finished or not, its latest history sample, the peak so far, the
last checkpoint. Live-safe: it reads only committed rows, while the run writes from another
process (``mcsflow status``, the pipeline's heartbeat)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from mcsflow.errors import InputFileError
from mcsflow.io.layout import CHECKPOINT_GROUP
from mcsflow.io.readers import open_group


@dataclass(frozen=True)
class RunStatus:
    """A run store's state. Strain [-], stress [Pa]; ``None`` where nothing is written yet.

    ``updated_utc``: when the ``history`` group last committed rows (ISO 8601, seconds);
    ``checkpoint_step``: the step of the last good checkpoint (``None``: none, e.g. finished).
    """

    path: str
    complete: bool
    samples: int
    step: int | None
    strain: float | None
    stress: float | None
    peak_stress: float | None
    peak_strain: float | None
    cracks_tensile: int | None
    cracks_shear: int | None
    checkpoint_step: int | None
    updated_utc: str | None

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able values."""
        return asdict(self)


def _checkpoint_step(store: Path) -> int | None:
    head = store / CHECKPOINT_GROUP / "zarr.json"
    if not head.is_file():
        return None
    current = json.loads(head.read_text("utf-8")).get("attributes", {}).get("current")
    if not current:
        return None
    ck = store / CHECKPOINT_GROUP / str(current) / "zarr.json"
    try:
        attrs = json.loads(ck.read_text("utf-8")).get("attributes", {})
    except (OSError, ValueError):  # replaced under us by the next checkpoint
        return None
    return int(attrs["step"]) if attrs.get("done") and "step" in attrs else None


def run_status(path: str | Path) -> RunStatus:
    """The status of the run store at ``path`` (raises :class:`InputFileError` if it is not
    one: no ``zarr.json``, or no ``history`` group, as in a specimen store)."""
    store = Path(path)
    if not (store / "zarr.json").is_file():
        raise InputFileError(f"{store}: not a Zarr v3 run store (no zarr.json)")
    head = store / "history" / "zarr.json"
    if not head.is_file():
        raise InputFileError(f"{store}: not a run store (no history group)")
    complete = bool(zarr.open_group(str(store), mode="r").attrs.get("complete", False))
    h = open_group(store, "history")
    n = int(h.sizes.get("sample", 0))
    updated = datetime.fromtimestamp(head.stat().st_mtime, UTC).isoformat(timespec="seconds")
    values: dict[str, Any] = dict.fromkeys(
        ("step", "strain", "stress", "peak_stress", "peak_strain", "cracks_tensile",
         "cracks_shear"),
    )  # fmt: skip
    if n > 0:
        # the whole stress column for the peak; of the others only the rows needed
        stress = np.asarray(h["stress"].values)
        k = int(np.argmax(stress))
        strain = h["strain"].isel(sample=[k, n - 1]).values
        last = h[["step", "cracks_tensile", "cracks_shear"]].isel(sample=n - 1).load()
        values.update(
            step=int(last["step"]),
            strain=float(strain[1]),
            stress=float(stress[-1]),
            peak_stress=float(stress[k]),
            peak_strain=float(strain[0]),
            cracks_tensile=int(last["cracks_tensile"]),
            cracks_shear=int(last["cracks_shear"]),
        )
    return RunStatus(
        path=str(store),
        complete=complete,
        samples=n,
        checkpoint_step=_checkpoint_step(store),
        updated_utc=updated if n > 0 else None,
        **values,
    )
