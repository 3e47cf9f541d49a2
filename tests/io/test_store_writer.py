"""Buffered writers: exact rows, whole-chunk appends, strict variable/dtype checks, faults."""

from __future__ import annotations

import errno
import time
from pathlib import Path

import numpy as np
import pytest
import zarr
from iohelpers import concat, random_rows, rows
from zarr.core.array import AsyncArray

from mcsflow.errors import RunError
from mcsflow.io import RunStore, open_group, validate_store


def _chunk_files(array_dir: Path) -> dict[str, int]:
    """Chunk (or shard) file -> inode; an atomic rewrite gives a new inode."""
    return {
        str(p.relative_to(array_dir)): p.stat().st_ino
        for p in (array_dir / "c").rglob("*")
        if p.is_file()
    }


@pytest.mark.parametrize("group", ["history", "cracks", "ae_taps"])
def test_random_appends_and_partial_flushes_keep_every_row(
    store: RunStore, group: str, rng: np.random.Generator
) -> None:
    writer = store.writers[group]
    parts = []
    for _ in range(15):
        n = int(rng.integers(0, 40))
        part = random_rows(group, n, rng)
        writer.append(part)
        parts.append(part)
        if rng.random() < 0.2:
            writer.flush(partial=True)  # a checkpoint: short tail, rewritten by the next write
    store.close()
    want = concat(parts)
    ds = open_group(store.path, group)
    assert ds.sizes[writer.row_dim] == len(want["step" if group != "ae_taps" else "crack"])
    for name, values in want.items():
        np.testing.assert_array_equal(ds[name].values, values)


def test_appends_write_whole_chunks_only(store: RunStore) -> None:
    """Between checkpoints no chunk file is ever rewritten (the slow-append trap)."""
    w = store.cracks
    step_dir = store.path / "cracks" / "step"
    w.append(rows("cracks", 0, 5))
    assert _chunk_files(step_dir) == {}  # buffered
    w.append(rows("cracks", 5, 27))  # 32 rows: exactly 2 chunks
    first = _chunk_files(step_dir)
    assert len(first) == 2 and w.committed_rows == 32 and w.pending_rows == 0
    for k in range(10):
        w.append(rows("cracks", 32 + 7 * k, 7))
    later = _chunk_files(step_dir)
    assert {k: later[k] for k in first} == first  # old chunks untouched
    assert len(later) == (32 + 70) // 16


def test_partial_flush_then_next_write_completes_chunk(store: RunStore) -> None:
    w = store.cracks
    w.append(rows("cracks", 0, 20))
    w.flush(partial=True)
    assert w.committed_rows == 20
    w.append(rows("cracks", 20, 12))  # fills chunk 1 (rows 16..31) -> rewritten once
    assert w.committed_rows == 32 and w.pending_rows == 0
    ds = open_group(store.path, "cracks")
    np.testing.assert_array_equal(ds.fn.values, rows("cracks", 0, 32)["fn"])


def test_sharded_group_writes_whole_shards(store: RunStore) -> None:
    w = store.ae_taps
    assert w.unit == 64  # 16-row chunks, 4 chunks per shard
    w.append(rows("ae_taps", 0, 200))
    assert w.committed_rows == 192
    files = _chunk_files(store.path / "ae_taps" / "fx")
    assert len(files) == 3  # one file per shard, not per chunk
    store.close()
    ds = open_group(store.path, "ae_taps")
    assert ds.fx.chunks == ((64, 64, 64, 8),)  # dask chunks = shards
    np.testing.assert_array_equal(ds.offset.values, rows("ae_taps", 0, 200)["offset"])


def test_wrong_variable_set_or_dtype_is_rejected(store: RunStore) -> None:
    w = store.cracks
    good = rows("cracks", 0, 4)
    missing = {k: v for k, v in good.items() if k != "mode"}
    with pytest.raises(ValueError, match=r"missing \['mode'\]"):
        w.append(missing)
    with pytest.raises(ValueError, match=r"extra \['zzz'\]"):
        w.append({**good, "zzz": np.zeros(4)})
    with pytest.raises(TypeError, match=r"cracks\.fn: dtype float32"):
        w.append({**good, "fn": good["fn"].astype(np.float32)})  # would truncate silently
    with pytest.raises(TypeError, match=r"cracks\.step: dtype float64"):
        w.append({**good, "step": np.full(4, np.nan)})  # NaN would become INT64_MIN
    with pytest.raises(ValueError, match="different lengths"):
        w.append({**good, "x": np.zeros(5)})
    with pytest.raises(ValueError, match="1-D"):
        w.append({**good, "x": np.zeros((4, 1))})
    with pytest.raises(TypeError, match="numpy array"):
        w.append({**good, "x": [0.0] * 4})
    assert w.total_rows == 0


def test_failed_flush_trims_only_after_every_write_has_landed(
    store: RunStore, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first variable's write fails at once while the others are still growing their
    arrays: the trim must wait for them, or a late resize grows an array past the commit."""
    import asyncio

    w = store.cracks
    w.append(rows("cracks", 0, 32))
    calls = {"resize": 0, "setitem": 0}
    resize, setitem = AsyncArray.resize, AsyncArray.setitem

    async def slow_resize(self: AsyncArray, shape: tuple[int], *a: object, **k: object) -> None:  # type: ignore[type-arg]
        if shape[0] > self.shape[0]:  # a grow of the flush (the trim shrinks)
            calls["resize"] += 1
            if calls["resize"] > 1:  # every variable but the first grows late
                await asyncio.sleep(0.2)
        await resize(self, shape, *a, **k)  # type: ignore[arg-type]

    async def failing(self: AsyncArray, selection: object, value: object) -> None:  # type: ignore[type-arg]
        calls["setitem"] += 1
        if calls["setitem"] == 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        await setitem(self, selection, value)  # type: ignore[arg-type]

    monkeypatch.setattr(AsyncArray, "resize", slow_resize)
    monkeypatch.setattr(AsyncArray, "setitem", failing)
    with pytest.raises(RunError, match="trimmed to 32"):
        w.append(rows("cracks", 32, 16))
    time.sleep(0.5)  # long enough for a late grow to land, had the trim not waited for it
    monkeypatch.undo()
    assert calls["resize"] == len(w.variables)  # every variable's write was started
    for name in w.variables:
        assert zarr.open_array(str(store.path / "cracks" / name), mode="r").shape == (32,)


def test_disk_full_during_flush(store: RunStore, monkeypatch: pytest.MonkeyPatch) -> None:
    """ENOSPC mid-flush: one-line RunError, store trimmed to the last commit and openable."""
    w = store.cracks
    w.append(rows("cracks", 0, 32))
    calls = {"n": 0}
    original = AsyncArray.setitem

    async def failing(self: AsyncArray, selection: object, value: object) -> None:  # type: ignore[type-arg]
        calls["n"] += 1
        if calls["n"] > 5:  # a few variables of the next flush land, then the disk is full
            raise OSError(errno.ENOSPC, "No space left on device")
        await original(self, selection, value)  # type: ignore[arg-type]

    monkeypatch.setattr(AsyncArray, "setitem", failing)
    with pytest.raises(RunError) as info:
        w.append(rows("cracks", 32, 16))
    monkeypatch.undo()
    msg = str(info.value)
    assert "\n" not in msg and "No space left on device" in msg and "trimmed to 32" in msg
    for name in w.variables:
        assert zarr.open_array(str(store.path / "cracks" / name), mode="r").shape == (32,)
    ds = open_group(store.path, "cracks", retries=1)
    np.testing.assert_array_equal(ds.step.values, rows("cracks", 0, 32)["step"])
    with pytest.raises(RunError):
        w.append(rows("cracks", 48, 1))  # the writer stays failed
    with pytest.raises(RunError):
        store.close(complete=True)
    assert open_group(store.path, "cracks").sizes["crack"] == 32
    assert validate_store(store.path) == []
    resumed = RunStore.open_for_resume(store.path)  # no checkpoint: start over
    assert resumed.cracks.committed_rows == 0
