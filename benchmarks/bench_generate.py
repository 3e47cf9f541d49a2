"""Benchmark: specimen generation at the paper's scale (or a given scale) with result checks.

Usage: ``python benchmarks/bench_generate.py [--scale 1.0] [--repeats 1] [--out bench.json]
[--save specimen.zarr]``.
Times every stage (PSD, crystals = seed assignment, placement, packing, bonding) and checks the
counts against the paper (165,244 sand discs and 33,955 seeds, each within 5 % at scale 1,
scaled by scale² otherwise) and the packing targets (porosity 0.139 ± 0.005, calcite seed-disc
area 0.031 ± 0.002), that the final frictional relaxation reached its KE and unbalanced-force
limits and that the contact pressure inside is the installed stress (no locked-in stress).
Prints one JSON line; exit code 1 if a check fails.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

PAPER_SAND = 165_244
PAPER_SEEDS = 33_955


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--save", type=Path, default=None, help="also write the specimen store here")
    args = ap.parse_args()

    from mcsflow.config import load_study
    from mcsflow.specimen.build import build_specimen

    study = load_study(Path(__file__).resolve().parents[1] / "workflows/typical_conditions.toml")
    # warm-up at small scale so numba compilation is not in the figure
    build_specimen(study, scale=0.1, seed=1)
    runs = []
    spec = None
    for k in range(args.repeats):
        t = time.perf_counter()
        spec = build_specimen(study, scale=args.scale, seed=args.seed if args.seed else None)
        runs.append(time.perf_counter() - t)
        print(f"run {k}: {runs[-1]:.1f} s", file=sys.stderr, flush=True)
    assert spec is not None
    s2 = args.scale**2
    iso = study.packing.isotropic_stress
    summ = spec.summary()
    checks = {
        "sand_count_within_5pct": abs(summ["sand_discs"] / (PAPER_SAND * s2) - 1) <= 0.05,
        "seed_count_within_5pct": abs(summ["calcite_seeds"] / (PAPER_SEEDS * s2) - 1) <= 0.05,
        "porosity_0.139+-0.005": abs(summ["porosity"] - 0.139) <= 0.005,
        "calcite_0.031+-0.002": abs(summ["calcite_fraction"] - 0.031) <= 0.002,
        "under_5_min": statistics.median(runs) <= 300.0,
        "seed_assignment_under_2s": spec.attrs["timings"]["crystals"] < 2.0,
        "relaxed_below_limits": bool(spec.attrs["packing"]["converged"]),
        # no locked-in stress: the contact pressure inside matches the walls' isotropic stress
        "contact_pressure_within_tolerance": abs(
            spec.attrs["packing"]["final"].get("contact_pressure", float("inf")) / iso - 1
        )
        <= study.packing.stress_tolerance,
    }
    out = {
        "scale": args.scale,
        "median_seconds": statistics.median(runs),
        "runs_seconds": runs,
        "timings": spec.attrs["timings"],
        "summary": summ,
        "packing": spec.attrs["packing"],
        "porosity_interior": spec.interior_porosity(),
        "psd_max_deviation": spec.attrs["psd_max_deviation"],
        "morphology": spec.attrs["morphology"],
        "baseline_morphology": spec.attrs["baseline_morphology"],
        "checks": checks,
    }
    text = json.dumps(out)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    if args.save:
        from mcsflow.commands.generate import write_specimen_store

        write_specimen_store(spec, args.save, study.to_json())
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
