"""Cost of the body-wide AE taps on a break-heavy run: the same state stepped with taps on/off.

Workload: a specimen (the ``specimen`` group of a store written by ``mcsflow generate`` or
``mcsflow run``; crystals as clumps), built as the run layer builds it (Table 2 micro-parameters,
Δt from ``[engine]``, W_max sized from ``[ae]``), with every bond's strengths scaled by
``--weaken`` and the platens moving at ``--speed`` m/s each, so that cracks form continuously.
After ``--prerun`` steps the state is checkpointed; ``--steps`` steps are then timed from it
with taps on and off, interleaved within each repeat (the machine's load drifts), and the
medians compared (wall time, and the process's CPU time, which other jobs on the machine
disturb less).  The timed part ends with the drains a run makes (cracks, tap rows, body-tap
rows: with taps off the cracks are still collected).  Prints one JSON line.

Usage: ``python benchmarks/bench_ae_taps.py STORE [--study workflows/typical_conditions.toml]
[--scale 0.1] [--steps 1500] [--repeats 3] [--threads 2]``.

``--run OUT_DIR``: instead, the whole run of the study (``mcsflow run`` through
:func:`mcsflow.runner.start_run` on STORE's specimen, store written under OUT_DIR, to the stop
rule), with taps on and off (set after the relaxation, which breaks no bond), interleaved.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from pathlib import Path

from mcsflow.config.study import Study, load_study
from mcsflow.engine import Simulation
from mcsflow.engine.kernels import layout as L
from mcsflow.loading.checks import required_window_steps, set_timestep
from mcsflow.materials import table_from_config
from mcsflow.runner import set_tap_rule
from mcsflow.specimen.build import build_simulation, load_specimen

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("store", type=Path)
    ap.add_argument("--study", type=Path, default=ROOT / "workflows" / "typical_conditions.toml")
    ap.add_argument("--scale", type=float, default=0.1)
    ap.add_argument("--weaken", type=float, default=0.3)
    ap.add_argument("--speed", type=float, default=0.5)
    ap.add_argument("--prerun", type=int, default=1500)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--run", type=Path, default=None, help="time whole runs, stores here")
    ap.add_argument(
        "--ae-taps", choices=("event", "window_max"), default=None, help="output.ae_taps"
    )
    ap.add_argument("--margin", type=float, default=None, help="output.ae_tap_margin")
    args = ap.parse_args()
    study = load_study(args.study)
    out_upd: dict[str, object] = {}
    if args.ae_taps is not None:
        out_upd["ae_taps"] = args.ae_taps
    if args.margin is not None:
        out_upd["ae_tap_margin"] = args.margin
    study = study.model_copy(
        update={
            "geometry": study.geometry.model_copy(update={"scale": args.scale}),
            "output": study.output.model_copy(update=out_upd),
        }
    )
    if args.run is not None:
        whole_runs(study, args.store, args.run, args.repeats)
        return
    sim = build_simulation(load_specimen(args.store), study)
    set_timestep(study.engine, sim)
    table = table_from_config(study.materials, study.base_dir)
    need = required_window_steps(study.ae, sim, table)
    wmax = math.ceil(study.ae.window_max_factor * need)
    sim.set_window_max(wmax)
    set_tap_rule(study, sim, table)
    s = sim.state
    s.bond_ten[:] *= args.weaken
    s.bond_coh[:] *= args.weaken
    sim.set_wall_velocity(2, 0.0, args.speed)  # bottom platen up
    sim.set_wall_velocity(3, 0.0, -args.speed)  # top platen down
    sim.threads = args.threads
    sim.run(args.prerun)
    sim.drain_cracks(final=False)
    sim.drain_taps(final=False)
    sim.drain_body_taps()
    ck = sim.get_state()
    times: dict[bool, list[float]] = {True: [], False: []}
    cpu: dict[bool, list[float]] = {True: [], False: []}
    out: dict[str, float | int | str | list[float]] = {}
    for _ in range(args.repeats):
        for taps in (True, False):
            d = {k: v.copy() for k, v in ck.items()}
            d["engine.iv"][L.IV_TAPS_ON] = 1 if taps else 0
            run = Simulation.from_state(d, sim.table, threads=args.threads)
            c0 = sum(run.crack_counts())
            t0, u0 = time.perf_counter(), time.process_time()
            run.run(args.steps)
            # the rows a run hands to its store, taps on or off (the crack rows either way)
            cracks = run.drain_cracks(final=True)
            tap_rows = run.drain_taps(final=True)
            body_rows = run.drain_body_taps()
            times[taps].append(time.perf_counter() - t0)
            cpu[taps].append(time.process_time() - u0)
            key = "taps" if taps else "no_taps"
            out[f"{key}_cracks"] = sum(run.crack_counts()) - c0
            out[f"{key}_crack_rows"] = int(cracks["step"].size)
            out[f"{key}_tap_rows"] = int(tap_rows["crack"].size)
            out[f"{key}_body_tap_rows"] = int(body_rows["step"].size)
    out.update(
        {
            "n_discs": s.n_discs,
            "n_clumps": s.n_clumps,
            "window_max": wmax,
            "steps": args.steps,
            "ae_taps": study.output.ae_taps,
            "ae_tap_margin": study.output.ae_tap_margin,
        }
    )
    out.update(_compare(times, cpu))
    print(json.dumps(out))


def whole_runs(study: Study, specimen: Path, out_dir: Path, repeats: int) -> None:
    """Wall time of the study's run with taps on and off (interleaved); one JSON line."""
    from mcsflow.runner import start_run

    times: dict[bool, list[float]] = {True: [], False: []}
    cpu: dict[bool, list[float]] = {True: [], False: []}
    out: dict[str, object] = {}
    for rep in range(repeats):
        for taps in (True, False) if rep % 2 == 0 else (False, True):  # no order bias
            key = "taps" if taps else "no_taps"
            job = start_run(study, out_dir / f"{key}.zarr", specimen=specimen, overwrite=True)
            job.sim._iv[L.IV_TAPS_ON] = 1 if taps else 0
            t0, u0 = time.perf_counter(), time.process_time()
            summary = job.run()
            times[taps].append(time.perf_counter() - t0)
            cpu[taps].append(time.process_time() - u0)
            out[f"{key}_cracks"] = summary.cracks
            out[f"{key}_steps"] = summary.steps
            out[f"{key}_peak_stress_Pa"] = summary.peak_stress_Pa
    out.update(_compare(times, cpu))
    print(json.dumps(out))


def _compare(times: dict[bool, list[float]], cpu: dict[bool, list[float]]) -> dict[str, object]:
    """Medians of the wall and CPU times with taps on (True) and off, every repeat, the
    overheads and the load average."""
    on, off = statistics.median(times[True]), statistics.median(times[False])
    c_on, c_off = statistics.median(cpu[True]), statistics.median(cpu[False])
    return {
        "taps_s": on,
        "no_taps_s": off,
        "taps_all_s": times[True],
        "no_taps_all_s": times[False],
        "overhead": on / off - 1.0,
        "share_of_wall_time": (on - off) / on,
        "taps_cpu_s": c_on,
        "no_taps_cpu_s": c_off,
        "taps_cpu_all_s": cpu[True],
        "no_taps_cpu_all_s": cpu[False],
        "cpu_overhead": c_on / c_off - 1.0,
        "load_avg": os.getloadavg()[0],
    }


if __name__ == "__main__":
    main()
