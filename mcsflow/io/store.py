"""The run store writer: create / resume, appendable groups, snapshots, checkpoints, close.

One writer per store. Typical use by the run layer::

    store = RunStore.create(out, config_json=study.to_json(), seed=seed, attrs={"scale": 0.1},
                            chunk_rows=study.output.chunk_rows)
    store.write_group("specimen", specimen_ds)
    store.set_group_attrs("ae_taps", window_max=200, timestep=dt)
    ... each block: store.history.append({...}); store.cracks.append({...}); store.ae_taps.append
    ... at a monitoring point: store.write_snapshot("A", discs={...}, contacts={...}, step=...)
    ... every N steps: store.checkpoint(step, engine.state_arrays(), extra={...})
    store.close(complete=True)

After a crash: ``store = RunStore.open_for_resume(out); ck = store.load_checkpoint()``; the
groups are already trimmed to ``ck.marks`` (or emptied if there is no checkpoint); restore the
engine from ``ck.state`` and go on appending.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import numpy as np
import xarray as xr
import zarr

from mcsflow._version import __version__
from mcsflow.errors import InputFileError, RunError
from mcsflow.io import checkpoint as ckpt
from mcsflow.io.atomic import consolidate, write_group_atomic
from mcsflow.io.layout import (
    APPENDABLE,
    COMMITTED,
    SCHEMA_VERSION,
    SNAPSHOTS,
    is_hidden,
    layout_major,
)
from mcsflow.io.metadata import git_revision, package_versions
from mcsflow.io.writer import GroupWriter
from mcsflow.registry import apply_attrs, group_specs

#: Default rows per chunk of each appendable group (history rows are few and small).
DEFAULT_CHUNK_ROWS: dict[str, int] = {
    "history": 4096,
    "cracks": 65_536,
    "ae_taps": 65_536,
    "ae_body_taps": 65_536,
}
#: Chunks per shard (the tap groups grow to millions of rows: one file per shard, not per chunk).
DEFAULT_SHARD_CHUNKS: dict[str, int] = {"ae_taps": 8, "ae_body_taps": 8}


def _empty_group_dataset(name: str) -> xr.Dataset:
    specs = group_specs(name)
    dim = APPENDABLE[name]
    ds = xr.Dataset({k: ((dim,), np.zeros(0, dtype=s.dtype)) for k, s in specs.items()})
    return apply_attrs(ds, name, strict=True)


class RunStore:
    """Writer of one run store (Zarr v3 folder). Use :meth:`create` or :meth:`open_for_resume`.

    Attributes
    ----------
    path:
        The store folder.
    writers:
        One :class:`GroupWriter` per appendable group (``history``, ``cracks``, ``ae_taps``,
        ``ae_body_taps``).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._root = zarr.open_group(str(path), mode="r+", use_consolidated=False)
        self.writers: dict[str, GroupWriter] = {}
        for name in APPENDABLE:
            group = zarr.open_group(str(path), path=name, mode="r+", use_consolidated=False)
            self.writers[name] = GroupWriter(group, name, group_specs(name))
        self._closed = False

    # ------------------------------------------------------------ construction
    @classmethod
    def create(
        cls,
        path: str | Path,
        *,
        config_json: str,
        seed: int,
        attrs: Mapping[str, Any] | None = None,
        overwrite: bool = False,
        chunk_rows: int | Mapping[str, int] | None = None,
        shard_chunks: Mapping[str, int] | None = None,
    ) -> RunStore:
        """Create a new run store with empty appendable groups and the root attrs.

        Parameters
        ----------
        path:
            Store folder to create (conventionally ``*.zarr``).
        config_json:
            The full resolved study as JSON text (``Study.to_json()``).
        seed:
            The run's seed (root attr ``seed``).
        attrs:
            Further JSON-compatible root attrs (e.g. ``scale``, ``threads``).
        overwrite:
            Replace an existing run store. A path that exists without ``overwrite`` is an
            :class:`InputFileError`; so is an existing folder that is not a run store (never
            deleted, even with ``overwrite``).
        chunk_rows:
            Rows per chunk: one int for ``cracks`` and ``ae_taps`` (``output.chunk_rows``;
            ``history`` keeps ``min(4096, n)``), or a dict per group.
        shard_chunks:
            Chunks per shard per group (default ``{"ae_taps": 8}``; 1 = unsharded). A sharded
            group buffers and writes whole shards.
        """
        p = Path(path)
        try:
            json.loads(config_json)
        except (TypeError, ValueError) as err:
            raise ValueError(f"config_json is not valid JSON: {err}") from None
        if p.exists():
            if not overwrite:
                raise InputFileError(
                    f"{p}: exists; use --resume to continue it or --overwrite to replace it"
                )
            if not (p / "zarr.json").is_file() and (p.is_file() or any(p.iterdir())):
                raise InputFileError(f"{p}: exists and is not a run store; not overwriting it")
            shutil.rmtree(p) if p.is_dir() else p.unlink()
        rows = dict(DEFAULT_CHUNK_ROWS)
        if isinstance(chunk_rows, int):
            rows.update({"cracks": chunk_rows, "ae_taps": chunk_rows, "ae_body_taps": chunk_rows})
            rows["history"] = min(rows["history"], chunk_rows)
        elif chunk_rows is not None:
            rows.update(chunk_rows)
        shards = dict(DEFAULT_SHARD_CHUNKS)
        shards.update(shard_chunks or {})
        root_attrs: dict[str, Any] = {
            "mcsflow_schema_version": SCHEMA_VERSION,
            "mcsflow_version": __version__,
            "config": config_json,
            "package_versions": package_versions(),
            "git_revision": git_revision(),
            "seed": int(seed),
            "complete": False,
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        for key in attrs or {}:
            if key in root_attrs:
                raise ValueError(f"root attr {key!r} is set by the store")
        root_attrs.update(dict(attrs or {}))
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            zarr.open_group(str(p), mode="w-", zarr_format=3, attributes=root_attrs)
            for name, dim in APPENDABLE.items():
                chunk = int(rows[name])
                n_shard = max(1, int(shards.get(name, 1)))
                enc: dict[str, Any] = {"chunks": (chunk,)}
                if n_shard > 1:
                    enc["shards"] = (chunk * n_shard,)
                ds = _empty_group_dataset(name)
                ds.to_zarr(
                    str(p),
                    group=name,
                    mode="w-",
                    zarr_format=3,
                    consolidated=False,
                    encoding={k: dict(enc) for k in ds.data_vars},
                )
                g = zarr.open_group(str(p), path=name, mode="r+", use_consolidated=False)
                g.attrs.update(
                    {
                        "row_dim": dim,
                        "chunk_rows": chunk,
                        "write_rows": chunk * n_shard,
                        "read_rows": chunk * n_shard,
                        COMMITTED: 0,
                    }
                )
            zarr.open_group(str(p), path=SNAPSHOTS, mode="w-", zarr_format=3)
        except OSError as err:
            raise RunError(f"{p}: cannot create run store: {err.strerror or err}") from None
        return cls(p)

    @staticmethod
    def check_resumable(path: str | Path) -> Any:
        """The root attrs of a store this version can resume; else a one-line
        :class:`InputFileError` (no store, not readable, not mcsflow's, or written with another
        store layout: its engine state and tap groups differ)."""
        p = Path(path)
        if not (p / "zarr.json").is_file():
            raise InputFileError(f"{p}: no run store to resume")
        try:
            attrs = zarr.open_group(str(p), mode="r", use_consolidated=False).attrs
        except (OSError, ValueError) as err:
            raise InputFileError(f"{p}: not a readable run store: {err}") from None
        if "mcsflow_schema_version" not in attrs:
            raise InputFileError(f"{p}: not an mcsflow run store")
        version = attrs["mcsflow_schema_version"]
        if layout_major(version) != layout_major(SCHEMA_VERSION):
            raise InputFileError(
                f"{p}: store layout {version} cannot be resumed by this version (layout "
                f"{SCHEMA_VERSION}); start the run again with --overwrite (`mcsflow analyse` "
                "still reads it)"
            )
        return attrs

    @classmethod
    def open_for_resume(cls, path: str | Path) -> RunStore:
        """Open an unfinished store to continue it after a crash, ``kill -9`` or Ctrl-C.

        Every appendable group is trimmed to the marks of the last good checkpoint (emptied if
        there is none) and snapshots taken after it are removed, so the resumed run appends
        exactly the rows an uninterrupted run would. Call :meth:`load_checkpoint` next.

        Raises :class:`InputFileError` if ``path`` is not a run store or the run is complete.
        """
        p = Path(path)
        attrs = cls.check_resumable(p)
        if any(not (p / g / "zarr.json").is_file() for g in APPENDABLE):
            raise InputFileError(f"{p}: not an mcsflow run store")
        if attrs.get("complete"):
            raise InputFileError(f"{p}: run is complete; nothing to resume (use --overwrite)")
        ckpt.remove_stale(p)
        store = cls(p)
        ck = ckpt.load_checkpoint(p)
        marks = ck.marks if ck is not None else {}
        for name, writer in store.writers.items():
            writer.trim(int(marks.get(name, 0)))
        keep = set(ck.snapshots) if ck is not None else set()
        for point in store.snapshot_points():
            if point not in keep:
                shutil.rmtree(p / SNAPSHOTS / point, ignore_errors=True)
        return store

    # ---------------------------------------------------------------- writers
    # one documented property per appendable group, each a lookup in ``writers``
    @property
    def history(self) -> GroupWriter:
        """Writer of ``history`` (dim ``sample``)."""
        return self.writers["history"]

    @property
    def cracks(self) -> GroupWriter:
        """Writer of ``cracks`` (dim ``crack``)."""
        return self.writers["cracks"]

    @property
    def ae_taps(self) -> GroupWriter:
        """Writer of ``ae_taps`` (dim ``tap``)."""
        return self.writers["ae_taps"]

    @property
    def ae_body_taps(self) -> GroupWriter:
        """Writer of ``ae_body_taps`` (dim ``body_tap``)."""
        return self.writers["ae_body_taps"]

    def set_group_attrs(self, name: str, **attrs: Any) -> None:
        """Set JSON-compatible attrs of a group (e.g. ``ae_taps``: ``window_max``, ``timestep``)."""
        if COMMITTED in attrs:
            raise ValueError(f"{COMMITTED} is managed by the writer")
        if name in self.writers:  # one handle per group: zarr rewrites attrs from its copy
            self.writers[name].set_attrs(attrs)
            return
        g = zarr.open_group(str(self.path), path=name, mode="r+", use_consolidated=False)
        g.attrs.update(attrs)

    def set_root_attrs(self, **attrs: Any) -> None:
        """Set further JSON-compatible root attrs (not ``complete``: see :meth:`close`)."""
        if "complete" in attrs:
            raise ValueError("complete is set by close(complete=True)")
        self._root.attrs.update(attrs)

    def write_group(self, name: str, ds: xr.Dataset, **kwargs: Any) -> None:
        """Write a whole group (e.g. ``specimen``) atomically; see :func:`write_group_atomic`."""
        if name in APPENDABLE:
            raise ValueError(f"{name} is appendable: use store.{name}.append")
        write_group_atomic(self.path, name, ds, **kwargs)

    # -------------------------------------------------------------- snapshots
    def snapshot_points(self) -> list[str]:
        """Names of the snapshots in the store."""
        base = self.path / SNAPSHOTS
        if not base.is_dir():
            return []
        return sorted(c.name for c in base.iterdir() if (c / "zarr.json").is_file())

    def write_snapshot(
        self,
        point: str,
        *,
        discs: Mapping[str, np.ndarray],
        contacts: Mapping[str, np.ndarray],
        step: int,
        time: float,
        strain: float,
        stress: float,
    ) -> None:
        """Write the full disc and contact state at a monitoring point as ``snapshots/<point>``.

        ``discs``: x, y, r, rotation, clump, vx, vy, omega (dim ``disc``); ``contacts``: i, j, fx,
        fy, cx, cy, bonded (dim ``contact``); exact registry dtypes (see
        ``data_schemas/variables/snapshots.toml``). Written atomically; a second write of the
        same point replaces it.
        """
        if not point or is_hidden(point) or "/" in point:
            raise ValueError(f"snapshot point name {point!r} is invalid")
        specs = group_specs(SNAPSHOTS)
        given = {**{k: ("disc", v) for k, v in discs.items()}}
        given.update({k: ("contact", v) for k, v in contacts.items()})
        if set(discs) & set(contacts):
            raise ValueError(
                f"snapshot: names in both discs and contacts: {set(discs) & set(contacts)}"
            )
        if set(given) != set(specs):
            raise ValueError(
                f"snapshots: variables differ: missing {sorted(set(specs) - set(given))}, "
                f"extra {sorted(set(given) - set(specs))}"
            )
        ds = xr.Dataset({k: ((dim,), np.asarray(v)) for k, (dim, v) in given.items()})
        ds.attrs.update(
            {
                "point": point,
                "step": int(step),
                "time": float(time),
                "strain": float(strain),
                "stress": float(stress),
            }
        )
        write_group_atomic(self.path, f"{SNAPSHOTS}/{point}", apply_attrs(ds, SNAPSHOTS))

    # ------------------------------------------------------------- checkpoints
    def flush(self, *, partial: bool = False) -> dict[str, int]:
        """Flush every writer (see :meth:`GroupWriter.flush`); returns committed rows per group."""
        return {name: w.flush(partial=partial) for name, w in self.writers.items()}

    def checkpoint(
        self,
        step: int,
        engine_state: Mapping[str, np.ndarray],
        extra: Mapping[str, Any] | None = None,
    ) -> dict[str, int]:
        """Save the engine state and every writer's high-water mark, atomically.

        Flushes all writers (partial tails included) so the marks are the committed rows, then
        writes the checkpoint (:mod:`mcsflow.io.checkpoint`). ``engine_state``: name -> array
        (bool/int/float, any shape), restored bit for bit by :meth:`load_checkpoint`;
        ``extra``: JSON-compatible run-layer state. Returns the marks.

        Raises :class:`RunError` (one line) on an I/O error; the previous checkpoint stays good.
        """
        marks = self.flush(partial=True)
        try:
            ckpt.save_checkpoint(
                self.path,
                step=step,
                state=engine_state,
                extra=dict(extra or {}),
                marks=marks,
                snapshots=tuple(self.snapshot_points()),
            )
        except OSError as err:
            raise RunError(
                f"{self.path}: checkpoint at step {step} failed ({err.strerror or err}); "
                "the previous checkpoint is kept"
            ) from None
        return marks

    def load_checkpoint(self) -> ckpt.Checkpoint | None:
        """The last good checkpoint, or ``None`` (then the run starts from step 0)."""
        return ckpt.load_checkpoint(self.path)

    # ------------------------------------------------------------------ close
    @property
    def complete(self) -> bool:
        """True once :meth:`close` with ``complete=True`` has run."""
        return bool(self._root.attrs.get("complete", False))

    def close(self, *, complete: bool = False, keep_checkpoint: bool = False) -> None:
        """Flush all buffered rows (partial tails included) and close.

        With ``complete=True`` (the run reached its stop rule): drop the checkpoint (unless
        ``keep_checkpoint``), set root ``complete = True`` and consolidate the metadata once.
        Without it (Ctrl-C after a checkpoint, an error) the store stays resumable.
        """
        if self._closed:
            return
        failed = [w for w in self.writers.values() if w._failed is not None]
        if not failed:
            self.flush(partial=True)
        self._closed = True
        if failed:
            raise RunError(failed[0]._failed or "write failed")
        if complete:
            if not keep_checkpoint:
                ckpt.remove_checkpoints(self.path)
            self._root.attrs["complete"] = True
            consolidate(self.path)

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        elif not self._closed:
            self._closed = True  # an error: leave the store as committed, resumable
