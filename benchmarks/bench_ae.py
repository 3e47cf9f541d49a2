"""Benchmark of the AE stage: a synthetic store of 10,000 cracks analysed in-process, on 1 and on
2 Dask workers (median of repeats).  Checks that the three catalogs are identical and sane.

Usage: ``python benchmarks/bench_ae.py [--cracks 10000] [--window-max 150] [--repeats 3]``.
Workload: ``contacts_per_crack`` (8) contacts × (W_max + 1) steps of taps per crack.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from mcsflow.ae.catalog import build_catalog
from mcsflow.ae.parallel import dask_mapper
from mcsflow.ae.pipeline import compute_events
from mcsflow.ae.run import analyse_run
from mcsflow.ae.synthetic import random_store
from mcsflow.config.ae import AEConfig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cracks", type=int, default=10_000)
    ap.add_argument("--window-max", type=int, default=150)
    ap.add_argument("--contacts", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--store", type=Path, default=None, help="reuse/keep the store here")
    args = ap.parse_args()
    cfg = AEConfig()  # shear-wave windows, contact rule
    with tempfile.TemporaryDirectory(prefix="bench_ae_") as tmp:
        path = args.store or Path(tmp) / "bench.zarr"
        if not (path / "ae_taps" / "zarr.json").exists():
            t = time.perf_counter()
            random_store(path, args.cracks, args.window_max, contacts_per_crack=args.contacts)
            print(f"store: {path} written in {time.perf_counter() - t:.1f} s")
        n_taps = args.cracks * args.contacts * (args.window_max + 1)
        print(
            f"workload: {args.cracks} cracks, W_max = {args.window_max}, "
            f"{args.contacts} contacts/crack -> {n_taps:,} tap rows"
        )
        analyse_run(path, cfg, workers=0, write=False)  # warm-up: numba cache, page cache
        # modes are interleaved within every repeat so that each sees the same (shared) load
        modes = [
            "single process",
            "1 worker, incl. cluster start",
            "2 workers, incl. cluster start",
            "1 worker, running cluster",
            "2 workers, running cluster",
        ]
        times: dict[str, list[float]] = {m: [] for m in modes}
        results: dict[str, xr.Dataset] = {}
        with dask_mapper(workers=1) as m1, dask_mapper(workers=2) as m2:
            compute_events(path, cfg, m1)  # warm the workers
            compute_events(path, cfg, m2)
            runs = {
                modes[0]: lambda: analyse_run(path, cfg, workers=0, write=False),
                modes[1]: lambda: analyse_run(path, cfg, workers=1, write=False),
                modes[2]: lambda: analyse_run(path, cfg, workers=2, write=False),
                modes[3]: lambda: build_catalog(compute_events(path, cfg, m1)),
                modes[4]: lambda: build_catalog(compute_events(path, cfg, m2)),
            }
            for _ in range(args.repeats):
                for mode in modes:
                    t = time.perf_counter()
                    results[mode] = runs[mode]()
                    times[mode].append(time.perf_counter() - t)
        for mode in modes:
            ts = times[mode]
            print(
                f"{mode:32s}: median {statistics.median(ts):6.2f} s  "
                f"(runs {', '.join(f'{t:.2f}' for t in ts)})"
            )
        ref = results[modes[0]]
        for ds in results.values():
            xr.testing.assert_identical(ref, ds)
        assert int(ref.member_count.sum()) == args.cracks
        assert np.all(np.isfinite(ref.mw.values)) and np.all(ref.n_cracks.values >= 1)
        assert np.all(np.diff(ref.start_step.values) >= 0)
        print(
            f"catalog: {ref.sizes['event']} events, identical in all modes; "
            f"Mw {float(ref.mw.min()):.2f} .. {float(ref.mw.max()):.2f}"
        )


if __name__ == "__main__":
    main()
