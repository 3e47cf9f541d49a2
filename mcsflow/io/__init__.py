"""The run store (Zarr v3): writers, checkpoints, live-safe readers, schema validation.

Readers (used by ``mcsflow.ae`` and ``mcsflow.analysis``):

- :func:`open_run` -> :class:`xarray.DataTree` of the whole store, partial groups sliced to
  their commit;
- :func:`open_group` -> :class:`xarray.Dataset` of one group;
- :func:`write_group_atomic` replaces an analysis group (``events``) atomically.

Writers (used by the run layer): :class:`RunStore` (see ``docs/store.md``).

This package never imports the engine, the specimen builder or the loading protocol: a writer is
handed plain dicts of numpy arrays.
"""

from mcsflow.io.atomic import write_group_atomic
from mcsflow.io.checkpoint import Checkpoint
from mcsflow.io.readers import committed_rows, list_groups, open_group, open_run, run_config
from mcsflow.io.store import RunStore
from mcsflow.io.validate import render_group, validate_store
from mcsflow.io.writer import GroupWriter

__all__ = [
    "Checkpoint",
    "GroupWriter",
    "RunStore",
    "committed_rows",
    "list_groups",
    "open_group",
    "open_run",
    "render_group",
    "run_config",
    "validate_store",
    "write_group_atomic",
]
