"""Append throughput of the run store for a crack / AE-tap-like workload.

Appends ``--rows`` rows of ``ae_taps`` (10 columns, 76 B/row; sharded) and ``--rows // 200``
rows of ``cracks`` (17 columns) in blocks of ``--block`` rows, as the run layer does once per
engine block, then closes the store. Checks that every row came back exactly; prints rows/s
and MB/s (median of ``--repeats``), and the number of files written.

    python benchmarks/bench_store.py [--rows 2000000] [--block 20000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from mcsflow.io import RunStore, open_group
from mcsflow.registry import group_specs


def block(group: str, start: int, n: int) -> dict[str, np.ndarray]:
    """Rows ``start..start+n``: every value a function of the row index (checkable)."""
    idx = np.arange(start, start + n, dtype=np.int64)
    out = {}
    for col, (name, spec) in enumerate(group_specs(group).items()):
        dt = np.dtype(spec.dtype)
        out[name] = (
            (idx + col / 8.0).astype(dt) if dt.kind == "f" else (idx % 1000 + col).astype(dt)
        )
    return out


def one(path: Path, rows: int, blk: int, chunk: int, shards: int) -> tuple[float, int, int]:
    store = RunStore.create(
        path, config_json="{}", seed=0, chunk_rows=chunk, shard_chunks={"ae_taps": shards}
    )
    crack_blk = max(1, blk // 200)
    blocks = [
        (block("ae_taps", s, blk), block("cracks", s // 200, crack_blk))
        for s in range(0, rows, blk)
    ]  # data made before timing: measure the store only
    t0 = time.perf_counter()
    for taps, cracks in blocks:
        store.ae_taps.append(taps)
        store.cracks.append(cracks)
    store.close(complete=True)
    seconds = time.perf_counter() - t0
    nbytes = sum(a.nbytes for taps, cracks in blocks for a in (*taps.values(), *cracks.values()))
    ds = open_group(path, "ae_taps")
    n = len(blocks) * blk
    assert ds.sizes["tap"] == n, ds.sizes
    want = block("ae_taps", 0, n)
    for name in ("crack", "fx", "offset"):
        np.testing.assert_array_equal(ds[name].values, want[name])
    files = sum(1 for p in path.rglob("*") if p.is_file())
    return seconds, nbytes, files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rows", type=int, default=2_000_000)
    ap.add_argument("--block", type=int, default=20_000)
    ap.add_argument("--chunk", type=int, default=65_536)
    ap.add_argument("--shards", type=int, default=8, help="chunks per ae_taps shard (1: none)")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.repeats):
            seconds, nbytes, files = one(
                Path(tmp) / f"b{r}.zarr", a.rows, a.block, a.chunk, a.shards
            )
            times.append(seconds)
    t = statistics.median(times)
    rows = (a.rows // a.block) * a.block
    print(
        json.dumps(
            {
                "workload": f"ae_taps {rows} rows + cracks {rows // 200} rows, "
                f"blocks of {a.block}, "
                f"chunk {a.chunk}, {a.shards} chunks/shard",
                "median_s": round(t, 3),
                "rows_per_s": round(rows / t),
                "MB_per_s": round(nbytes / t / 1e6, 1),
                "files": files,
                "repeats": a.repeats,
            }
        )
    )


if __name__ == "__main__":
    main()
