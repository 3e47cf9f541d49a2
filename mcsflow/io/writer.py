"""Buffered appender of one growing group (``history``, ``cracks``, ``ae_taps``).

Rows arrive as dicts of 1-D numpy arrays (one entry per registry variable). They are buffered
and written in whole write units (one chunk, or one shard for a sharded group) so that the store
never rewrites a chunk during normal running; only :meth:`GroupWriter.flush` with
``partial=True`` (at a checkpoint or on close) writes a short tail, and the next write then
completes that chunk/shard (Zarr reads, merges and rewrites it; files are replaced atomically).

Commit protocol: every write resizes and fills each array, then sets the group attribute
``committed_rows`` (last). Readers slice to it; a resume trims every array back to a mark.
"""

from __future__ import annotations

import asyncio
from collections.abc import Mapping
from typing import Any

import numpy as np
import zarr
from zarr.core.array import AsyncArray
from zarr.core.sync import sync

from mcsflow.errors import RunError
from mcsflow.io.layout import COMMITTED
from mcsflow.registry import VarSpec


async def _one(arr: AsyncArray[Any], data: np.ndarray, start: int, stop: int) -> None:
    await arr.resize((stop,))
    await arr.setitem(slice(start, stop), data)


def _resize_and_fill(
    arrays: Mapping[str, zarr.Array], buf: Mapping[str, np.ndarray], start: int, stop: int
) -> None:
    """Grow every array to ``stop`` rows and write rows ``start:stop``, all arrays at once.

    The variables go concurrently through Zarr's async API (one event-loop round trip per
    flush instead of two per variable: about 10x fewer waits for a 17-variable group). If one
    of them fails, the others are still awaited before the first error is raised, so no write
    is still in flight when the caller trims the arrays back (it would grow one again).
    """

    async def all_of() -> list[BaseException | None]:
        return await asyncio.gather(
            *(_one(a.async_array, buf[k][: stop - start], start, stop) for k, a in arrays.items()),
            return_exceptions=True,
        )

    errors = [e for e in sync(all_of()) if isinstance(e, BaseException)]
    if errors:
        raise errors[0]


class GroupWriter:
    """Appender of one group; create it through :class:`mcsflow.io.RunStore`.

    Attributes
    ----------
    name:
        Group name (``"cracks"``).
    row_dim:
        Row dimension (``"crack"``).
    unit:
        Rows per write (chunk rows, or shard rows if sharded).
    """

    def __init__(self, group: zarr.Group, name: str, specs: Mapping[str, VarSpec]) -> None:
        self.name = name
        self.row_dim = str(group.attrs["row_dim"])
        self.unit = int(group.attrs["write_rows"])
        self._group = group
        self._specs = dict(specs)
        self._dtypes = {k: np.dtype(s.dtype) for k, s in self._specs.items()}
        self._arrays: dict[str, zarr.Array] = {k: group[k] for k in self._specs}  # type: ignore[misc]
        self._committed = int(group.attrs.get(COMMITTED, 0))
        self._buf = {k: np.empty(self.unit, dtype=dt) for k, dt in self._dtypes.items()}
        self._n = 0
        self._failed: str | None = None

    # ------------------------------------------------------------------ state
    @property
    def committed_rows(self) -> int:
        """Rows on disk and committed (the high-water mark a checkpoint records)."""
        return self._committed

    @property
    def pending_rows(self) -> int:
        """Rows buffered in memory, not yet on disk."""
        return self._n

    @property
    def total_rows(self) -> int:
        """Rows appended so far (committed + pending): the row index of the next append."""
        return self._committed + self._n

    @property
    def variables(self) -> tuple[str, ...]:
        """Names of the variables every append must provide."""
        return tuple(self._specs)

    def set_attrs(self, attrs: Mapping[str, object]) -> None:
        """Set group attrs through this writer's handle (the only one that writes the group)."""
        self._group.attrs.update(dict(attrs))

    # ----------------------------------------------------------------- checks
    def _check(self, rows: Mapping[str, np.ndarray]) -> int:
        keys = set(rows)
        want = set(self._specs)
        if keys != want:
            missing = sorted(want - keys)
            extra = sorted(keys - want)
            raise ValueError(
                f"{self.name}: append variables differ: missing {missing}, extra {extra}"
            )
        n: int | None = None
        for key, arr in rows.items():
            if not isinstance(arr, np.ndarray):
                raise TypeError(
                    f"{self.name}.{key}: expected a numpy array, got {type(arr).__name__}"
                )
            if arr.dtype != self._dtypes[key]:
                raise TypeError(
                    f"{self.name}.{key}: dtype {arr.dtype} differs from registry "
                    f"{self._dtypes[key]} (cast explicitly; no silent casts)"
                )
            if arr.ndim != 1:
                raise ValueError(f"{self.name}.{key}: expected 1-D rows, got shape {arr.shape}")
            if n is None:
                n = arr.shape[0]
            elif arr.shape[0] != n:
                raise ValueError(
                    f"{self.name}: variables have different lengths "
                    f"({key}: {arr.shape[0]}, expected {n})"
                )
        return int(n or 0)

    def _check_alive(self) -> None:
        if self._failed is not None:
            raise RunError(self._failed)

    # ----------------------------------------------------------------- append
    def append(self, rows: Mapping[str, np.ndarray]) -> None:
        """Append rows (dict: variable -> 1-D array, all of one length, exact registry dtypes).

        Raises ``ValueError``/``TypeError`` (nothing appended) if the variable set, a dtype or
        a length is wrong, and :class:`RunError` if a write fails (store trimmed to its commit).
        """
        self._check_alive()
        n = self._check(rows)
        start = 0
        while start < n:
            need = self._room()
            take = min(need - self._n, n - start)
            for key, arr in rows.items():
                self._buf[key][self._n : self._n + take] = arr[start : start + take]
            self._n += take
            start += take
            if self._n == need:
                self._write(self._n)

    def _room(self) -> int:
        """Rows that bring the disk length to the next write-unit boundary."""
        return self.unit - (self._committed % self.unit)

    def flush(self, *, partial: bool = False) -> int:
        """Write whole units that are ready; with ``partial`` also the short tail.

        Returns the committed row count. Call with ``partial=True`` only at a checkpoint or on
        close: it rewrites the last chunk (shard) on the next write.
        """
        self._check_alive()
        if self._n and (partial or self._n == self._room()):
            self._write(self._n)
        return self._committed

    def _write(self, k: int) -> None:
        start = self._committed
        stop = start + k
        try:
            _resize_and_fill(self._arrays, self._buf, start, stop)
            self._group.attrs[COMMITTED] = stop
        except Exception as err:  # I/O error, disk full, codec failure
            reason = getattr(err, "strerror", None) or str(err) or type(err).__name__
            self._failed = (
                f"{self.name}: write of rows {start}..{stop} failed ({reason}); "
                f"store trimmed to {start} committed rows"
            )
            self._n = 0
            self._trim_arrays(start, quiet=True)
            raise RunError(self._failed) from None
        self._committed = stop
        self._n = 0

    # ------------------------------------------------------------------- trim
    def _trim_arrays(self, rows: int, *, quiet: bool) -> None:
        for arr in self._arrays.values():
            try:
                if arr.shape[0] != rows:
                    arr.resize((rows,))
            except Exception:
                if not quiet:
                    raise

    def trim(self, rows: int) -> None:
        """Cut the group back to ``rows`` committed rows and drop the buffer (resume)."""
        if rows < 0:
            raise ValueError(f"{self.name}: cannot trim to {rows} rows")
        for key, arr in self._arrays.items():
            if arr.shape[0] < rows:
                raise RunError(
                    f"{self.name}.{key}: has {arr.shape[0]} rows, fewer than the mark {rows}"
                )
        self._trim_arrays(rows, quiet=False)
        self._group.attrs[COMMITTED] = rows
        self._committed = rows
        self._n = 0
        self._failed = None
