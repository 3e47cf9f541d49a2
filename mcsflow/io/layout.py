"""Names and constants of the run-store layout (see ``docs/store-layout.md``).

Only constants live here so that readers, writers and the schema generator agree on one list.
"""

from __future__ import annotations

from typing import Final

#: Version of the store layout; bump the major part on an incompatible change.
SCHEMA_VERSION: Final = "3.0"  # 3.0: body taps; 2.0: body ids, body-wide AE taps, bond energy

#: Appendable groups and their row dimension.
APPENDABLE: Final[dict[str, str]] = {
    "history": "sample",
    "cracks": "crack",
    "ae_taps": "tap",
    "ae_body_taps": "body_tap",
}

#: Parent group of the snapshot subgroups.
SNAPSHOTS: Final = "snapshots"

#: Names of the monitoring points that take a snapshot (paper's A..E, the peak, the end).
SNAPSHOT_POINTS: Final[tuple[str, ...]] = ("A", "B", "C", "D", "E", "peak", "final")

#: Zarr group holding the last good checkpoint (hidden from :func:`mcsflow.io.open_run`).
CHECKPOINT_GROUP: Final = "_checkpoint"

#: Group attribute with the committed row count of an appendable group (written last).
COMMITTED: Final = "committed_rows"

#: Groups whose JSON Schema is generated from the registry by ``python -m mcsflow.io.schemas``.
GENERATED_SCHEMAS: Final[tuple[str, ...]] = (
    "history",
    "cracks",
    "ae_taps",
    "ae_body_taps",
    "snapshots",
    "run",
    "analysis",
    "specimen",
)


def layout_major(version: object) -> int | None:
    """Major part of a store's ``mcsflow_schema_version`` ("2.0" -> 2); None if unreadable."""
    try:
        return int(str(version).split(".", 1)[0])
    except ValueError:
        return None


def is_hidden(name: str) -> bool:
    """True for store members that are machinery, not data (``_checkpoint``, temp names)."""
    return name.startswith(("_", "."))
