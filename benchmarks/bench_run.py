"""Benchmark of a compression run: steps, wall time, store size, and the cost of streaming.

Usage::

    .venv/bin/python benchmarks/bench_run.py --scale 0.1 [--threads 1] [--repeats 1]
        [--specimen s.zarr] [--config workflows/typical_conditions.toml] [--strain-limit E]
        [--platen-speed V]

For one specimen (generated once, or ``--specimen``) it runs the study twice per repeat from the
same relaxed start: with the real :class:`mcsflow.io.RunStore` and with a null store (same run
layer, probes, drains and snapshot arrays; nothing written). It checks that both runs reach the
same stop (same steps, peak and crack count, i.e. streaming does not change the physics) and
prints one JSON line per repeat and a summary: steps, loop wall time with/without store, the
streaming cost (median of repeats), store size on disk, and where the time of the stored run
went (engine ``run``, probes, drains, store calls).
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mcsflow.config import load_study
from mcsflow.io import RunStore
from mcsflow.runner import CompressionRun, _uniaxial, numba_threads, prepare

ROOT = Path(__file__).resolve().parents[1]


class _NullWriter:
    def __init__(self) -> None:
        self.total_rows = 0

    def append(self, rows: dict[str, np.ndarray]) -> None:
        self.total_rows += len(next(iter(rows.values())))

    def flush(self, *, partial: bool = False) -> int:
        return self.total_rows


class NullStore:
    """A store that keeps nothing: the run without streaming (``--no-store`` of this script)."""

    def __init__(self) -> None:
        self.history, self.cracks, self.ae_taps = _NullWriter(), _NullWriter(), _NullWriter()
        self.ae_body_taps = _NullWriter()

    def write_snapshot(self, point: str, **kwargs: Any) -> None:
        return None

    def checkpoint(self, step: int, engine_state: dict[str, np.ndarray], extra: Any) -> None:
        return None

    def close(self, *, complete: bool = False) -> None:
        return None


def _timed(obj: Any, name: str, acc: dict[str, float], key: str) -> None:
    fn: Callable[..., Any] = getattr(obj, name)

    def wrapper(*a: Any, **k: Any) -> Any:
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            acc[key] += time.perf_counter() - t

    setattr(obj, name, wrapper)


def one_run(study: Any, spec_path: Path | None, store_dir: Path | None) -> dict[str, Any]:
    """One run from a fresh simulation of the specimen; returns figures."""
    seed = study.study.seed
    prep = prepare(study, specimen=spec_path, seed=seed)
    sim = prep.sim
    if store_dir is not None:
        store: Any = RunStore.create(
            store_dir, config_json=study.to_json(), seed=seed, attrs={"scale": 0.0},
            chunk_rows=study.output.chunk_rows,
        )  # fmt: skip
        store.write_group("specimen", prep.specimen.to_dataset())
        store.set_group_attrs("ae_taps", window_max=sim.window_max, timestep=sim.dt)
        store.set_group_attrs("cracks", timestep=sim.dt)
    else:
        store = NullStore()
    test = _uniaxial(study, sim)
    with numba_threads(study.engine.threads):
        test.prepare()
    job = CompressionRun(study, store, sim, test, seed=seed)
    acc: dict[str, float] = defaultdict(float)
    _timed(sim, "run", acc, "engine_run")
    _timed(test, "probe", acc, "probe")
    _timed(sim, "drain_cracks", acc, "drain")
    _timed(sim, "drain_taps", acc, "drain")
    _timed(sim, "drain_body_taps", acc, "drain")
    _timed(sim, "get_state", acc, "get_state")
    _timed(sim, "contacts", acc, "contacts")
    for w in ("history", "cracks", "ae_taps", "ae_body_taps"):
        _timed(getattr(store, w), "append", acc, "store_append")
        _timed(getattr(store, w), "flush", acc, "store_flush")
    for m in ("write_snapshot", "checkpoint", "close"):
        _timed(store, m, acc, f"store_{m}")
    t0 = time.perf_counter()
    summary = job.run()
    wall = time.perf_counter() - t0
    size = 0
    if store_dir is not None:
        size = sum(f.stat().st_size for f in store_dir.rglob("*") if f.is_file())
    return {
        "discs": int(sim.state.n_discs),
        "steps": summary.steps,
        "stopped_by": summary.stopped_by,
        "peak_stress_Pa": summary.peak_stress_Pa,
        "cracks": summary.cracks,
        "wall_s": wall,
        "store_bytes": size,
        "breakdown_s": {k: round(v, 3) for k, v in sorted(acc.items())},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=ROOT / "workflows/typical_conditions.toml")
    ap.add_argument("--scale", type=float, default=0.1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--specimen", type=Path, default=None)
    ap.add_argument("--strain-limit", type=float, default=None)
    ap.add_argument(
        "--platen-speed",
        type=float,
        default=None,
        help="override loading.platen_speed [m/s]; e.g. 10x the default reaches cracking at "
        "scale 1 in a tenth of the steps, with 10x the cracks and tap rows per step (an upper "
        "bound of the streaming cost of the default run)",
    )
    args = ap.parse_args()
    over: dict[str, object] = {"geometry.scale": args.scale, "engine.threads": args.threads}
    if args.platen_speed is not None:
        over["loading.platen_speed"] = args.platen_speed
    base = load_study(args.config)
    if args.strain_limit is not None:  # a short run: keep the monitoring points it reaches
        over["loading.strain_limit"] = args.strain_limit
        over["loading.stop_min_strain"] = min(base.loading.stop_min_strain, args.strain_limit)
        over["loading.monitoring_strains"] = [
            e for e in base.loading.monitoring_strains if e < args.strain_limit
        ]
    study = base.with_overrides(**over)
    tmp = Path(tempfile.mkdtemp(prefix="bench_run_"))
    try:
        spec_path = args.specimen
        if spec_path is None:  # generate once, reuse for every run
            from mcsflow.commands.generate import write_specimen_store
            from mcsflow.specimen.build import build_specimen

            t = time.perf_counter()
            with numba_threads(args.threads):
                spec = build_specimen(study)
            gen = {"genesis_s": time.perf_counter() - t, "timings_s": spec.attrs.get("timings")}
            print(json.dumps(gen), flush=True)
            spec_path = tmp / "specimen.zarr"
            write_specimen_store(spec, spec_path, study.to_json())
        cost = []
        for k in range(args.repeats):
            with_store = one_run(study, spec_path, tmp / f"run{k}.zarr")
            without = one_run(study, spec_path, None)
            for key in ("steps", "peak_stress_Pa", "cracks", "stopped_by"):
                assert with_store[key] == without[key], (key, with_store[key], without[key])
            c = with_store["wall_s"] / without["wall_s"] - 1.0
            cost.append(c)
            row = {"repeat": k, "with_store": with_store, "without_store": without, "cost": c}
            print(json.dumps(row), flush=True)
            shutil.rmtree(tmp / f"run{k}.zarr", ignore_errors=True)
        print(
            f"scale {args.scale}: {with_store['discs']} discs, {with_store['steps']} steps "
            f"({with_store['stopped_by']}), loop {with_store['wall_s']:.1f} s with store, "
            f"{without['wall_s']:.1f} s without; streaming cost {100 * statistics.median(cost):.1f}"
            f" % (median of {args.repeats}); store {with_store['store_bytes'] / 2**20:.1f} MiB"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
