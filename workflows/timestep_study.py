#!/usr/bin/env python3
"""The largest stable time step of a specimen, measured: undamped energy drift against Δt.

Usage (from the repository root)::

    .venv/bin/python workflows/timestep_study.py --specimen s01.zarr --scale 0.1 \\
        --out docs/timestep [--factors 0.8,1,1.2,...] [--steps 20000] [--threads 2]

Two states of the study's specimen (``--study``, default ``workflows/typical_conditions.toml``):

- ``bonded``: the specimen as a run starts it (side walls removed, relaxed), platens stopped;
- ``cracked``: the same specimen loaded at the study's platen speed past its peak until the
  axial stress has dropped to ``--post-peak`` (0.9) of the peak, then the platens stopped and
  ``--settle`` steps run with the study's damping (the failing specimen comes to rest).

For each state and each factor f of ``--factors``: a copy of the state with local damping
α = 0 and Δt = f × Δt_est, where Δt_est is :meth:`Simulation.critical_timestep` of that state
(the estimate the default rule multiplies by ``engine.safety_factor``); every free disc gets a
seeded random velocity kick (``--kick`` m/s, normal per component) so all modes are excited;
then ``--steps`` steps with the total energy E = kinetic (synchronous, velocity-Verlet) +
elastic (contacts, walls, bonds) sampled every ``--every`` steps. With the platens still and no
damping E can only stay level or fall (friction, bond breaks); a step past the stability limit
makes it grow without bound (or the engine stops a run-away disc). Recorded per run: the
largest growth max(E)/E0 − 1, the final E/E0 − 1, the run-away status, the cracks made during
the test, and the wall time. Writes ``timestep.json`` and ``timestep.png`` into ``--out``.

The states are kept in ``--out`` (``state_<name>.npz``) so a second call with other factors
reuses them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
FP_DT, FP_ALPHA = 0, 1  # mcsflow.engine.kernels.layout: time step and local damping slots


def _load_study(path: Path, scale: float, threads: int):  # type: ignore[no-untyped-def]
    from mcsflow.config import load_study

    study = load_study(path)
    return study.with_overrides(**{"geometry.scale": scale, "engine.threads": threads})


def make_states(
    study: Any,
    specimen: Path | None,
    out: Path,
    post_peak: float,
    settle: int,
    say: Any,
    which: tuple[str, ...] = ("bonded", "cracked"),
) -> dict[str, dict[str, np.ndarray]]:
    """The engine states named in ``which`` (cached as npz in ``out``)."""
    from mcsflow.loading.uniaxial import UniaxialTest
    from mcsflow.runner import WALL_BOTTOM, WALL_LEFT, WALL_RIGHT, WALL_TOP, numba_threads, prepare

    paths = {k: out / f"state_{k}.npz" for k in which}
    if all(p.is_file() for p in paths.values()):
        return {k: dict(np.load(p)) for k, p in paths.items()}
    prep = prepare(study, specimen=specimen, seed=int(study.study.seed), log=say)
    sim = prep.sim
    test = UniaxialTest(
        sim, study.loading, bottom=WALL_BOTTOM, top=WALL_TOP, sides=(WALL_LEFT, WALL_RIGHT)
    )
    states: dict[str, dict[str, np.ndarray]] = {}
    with numba_threads(study.engine.threads):
        test.prepare()
        for w in (WALL_BOTTOM, WALL_TOP):
            sim.set_wall_velocity(w, 0.0, 0.0)
        states["bonded"] = sim.get_state()
        if "cracked" not in which:
            np.savez(paths["bonded"], **states["bonded"])
            return states
        peak, t0 = 0.0, time.perf_counter()
        while True:
            test.advance(500)  # the platen ramp, then full speed
            sim.drain_cracks()
            sim.drain_taps()
            p = test.probe(energies=False)
            peak = max(peak, p.stress)
            if peak > 0 and p.stress < post_peak * peak:
                break
            if p.strain > study.loading.strain_limit:
                raise SystemExit("no post-peak drop before the strain limit")
            if sim.step % 5000 == 0:
                say(
                    f"loading: step {sim.step}, strain {p.strain * 1e3:.3f} permille, "
                    f"stress {p.stress / 1e6:.3f} MPa, {time.perf_counter() - t0:.0f} s"
                )
        n_peak = sum(sim.crack_counts())
        for w in (WALL_BOTTOM, WALL_TOP):
            sim.set_wall_velocity(w, 0.0, 0.0)
        sim.run(settle)  # platens still, the study's damping: the failing specimen settles
        sim.drain_cracks()
        sim.drain_taps()
        say(
            f"cracked state at step {sim.step}: {n_peak} cracks when the platens stopped, "
            f"{sum(sim.crack_counts())} after {settle} settling steps"
        )
        states["cracked"] = sim.get_state()
    for k, st in states.items():
        np.savez(paths[k], **st)
    return states


def energy(sim: Any) -> float:
    """Total mechanical energy [J per m]: synchronous kinetic + elastic."""
    return float(sim.kinetic_energy(synchronous=True) + sim.strain_energy())


def trial(
    state: dict[str, np.ndarray],
    study: Any,
    factor: float,
    *,
    steps: int,
    every: int,
    kick: float,
    seed: int,
) -> dict[str, Any]:
    """One undamped run of ``steps`` at Δt = factor × the state's critical-step estimate."""
    from mcsflow.engine import Simulation
    from mcsflow.errors import RunError
    from mcsflow.materials import table_from_config
    from mcsflow.runner import numba_threads

    table = table_from_config(study.materials, study.base_dir)
    base = Simulation.from_state({k: v.copy() for k, v in state.items()}, table, threads=0)
    est = base.critical_timestep()
    d = base.get_state()
    d["engine.fp"][FP_DT] = factor * est  # past the setter's check on purpose
    d["engine.fp"][FP_ALPHA] = 0.0
    sim = Simulation.from_state(d, table, threads=study.engine.threads)
    s = sim.state
    free = s.clump < 0
    rng = np.random.default_rng(seed)
    s.vx[free] += rng.normal(0.0, kick, int(free.sum()))
    s.vy[free] += rng.normal(0.0, kick, int(free.sum()))
    cracks0 = sum(sim.crack_counts())
    e0 = energy(sim)
    trace = [(0, e0)]
    status = "ok"
    t0 = time.perf_counter()
    with numba_threads(study.engine.threads):
        done = 0
        while done < steps:
            try:
                sim.run(every)
            except RunError as err:
                status = f"run-away: {err}"
                break
            done += every
            sim.drain_cracks()
            sim.drain_taps()
            e = energy(sim)
            trace.append((done, e))
            if not math.isfinite(e) or e > 1e3 * e0:
                status = "energy grew 1000x"
                break
    seconds = time.perf_counter() - t0
    es = np.array([e for _, e in trace])
    return {
        "factor": factor,
        "dt_estimate": est,
        "dt": factor * est,
        "steps": done,
        "e0": e0,
        "max_growth": float(np.nanmax(es) / e0 - 1.0),
        "final_change": float(es[-1] / e0 - 1.0),
        "status": status,
        "cracks_during": int(sum(sim.crack_counts()) - cracks0),
        "seconds": seconds,
        "trace_step": [int(k) for k, _ in trace],
        "trace_ratio": [float(e / e0) for _, e in trace],
    }


def plot(results: dict[str, list[dict[str, Any]]], path: Path) -> None:
    """E/E0 traces per factor (one panel per state), max E/E0 and cracks against f."""
    from matplotlib import colormaps

    from mcsflow.plotting import new_figure, save

    fig = new_figure(11.0, 8.0)
    axes = fig.subplots(2, 2).ravel()
    factors = sorted({r["factor"] for rows in results.values() for r in rows})
    cmap = colormaps["viridis"]
    colour = {f: cmap(k / max(1, len(factors) - 1)) for k, f in enumerate(factors)}
    for ax, (name, rows) in zip(axes[:2], results.items(), strict=False):
        for r in rows:
            ax.plot(r["trace_step"], r["trace_ratio"], color=colour[r["factor"]],
                    label=f"f = {r['factor']:g}")  # fmt: skip
        ax.set_yscale("log")
        ax.set_xlabel("step")
        ax.set_ylabel("E / E0")
        ax.set_title(f"{name}: undamped, Δt = f × estimate")
        ax.legend(fontsize=6, loc="upper left", ncols=2)
    for name, rows in results.items():
        f = [r["factor"] for r in rows]
        axes[2].plot(f, [1.0 + max(r["max_growth"], 0.0) for r in rows], "o-", label=name)
        axes[3].plot(f, [r["cracks_during"] for r in rows], "o-", label=name)
    axes[2].set_yscale("log")
    axes[2].set_ylabel("max(E) / E0 (1: never above the start)")
    axes[3].set_yscale("symlog", linthresh=1.0)
    axes[3].set_ylabel("bonds broken during the test")
    for ax in axes[2:]:
        ax.set_xlabel("f = Δt / Δt_est")
        ax.axvline(0.8, color="grey", ls=":", label="default 0.8")
        ax.legend(fontsize=8, loc="upper left")
    save(fig, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="timestep_study.py", description=__doc__.splitlines()[0])
    ap.add_argument("--study", type=Path, default=HERE / "typical_conditions.toml")
    ap.add_argument("--specimen", type=Path, help="specimen store (default: generate it)")
    ap.add_argument("--scale", type=float, default=0.1)
    ap.add_argument("--factors", default="0.5,0.8,1.0,1.2,1.4,1.6,1.8,2.0,2.5")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--every", type=int, default=250)
    ap.add_argument("--kick", type=float, default=0.01, help="velocity kick [m/s]")
    ap.add_argument("--post-peak", type=float, default=0.9)
    ap.add_argument("--settle", type=int, default=10000, help="damped steps after stopping")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=20261215)
    ap.add_argument("--states", default="bonded,cracked")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--plot-only", action="store_true", help="redraw timestep.png from the JSON")
    a = ap.parse_args(argv)

    def say(msg: str) -> None:
        print(f"[timestep] {msg}", file=sys.stderr, flush=True)

    a.out.mkdir(parents=True, exist_ok=True)
    json_path = a.out / "timestep.json"
    if a.plot_only:
        plot(json.loads(json_path.read_text())["results"], a.out / "timestep.png")
        return 0
    study = _load_study(a.study, a.scale, a.threads)
    which = tuple(a.states.split(","))
    states = make_states(study, a.specimen, a.out, a.post_peak, a.settle, say, which)
    factors = [float(x) for x in a.factors.split(",")]
    old = json.loads(json_path.read_text()) if json_path.is_file() else {}
    results: dict[str, list[dict[str, Any]]] = old.get("results", {})
    for name in which:
        rows = {r["factor"]: r for r in results.get(name, [])}
        for f in factors:
            r = trial(states[name], study, f, steps=a.steps, every=a.every, kick=a.kick,
                      seed=a.seed)  # fmt: skip
            say(
                f"{name} f={f:g}: dt {r['dt']:.3e} s, max growth {r['max_growth']:+.3e}, "
                f"final {r['final_change']:+.3e}, {r['status']}, {r['cracks_during']} cracks, "
                f"{r['seconds']:.0f} s"
            )
            rows[f] = r
            results[name] = [rows[k] for k in sorted(rows)]
            doc = {
                "study": str(a.study),
                "scale": a.scale,
                "specimen": str(a.specimen),
                "steps": a.steps,
                "every": a.every,
                "kick_m_per_s": a.kick,
                "seed": a.seed,
                "threads": a.threads,
                "load_average": os.getloadavg(),
                "results": results,
            }
            json_path.write_text(json.dumps(doc, indent=1) + "\n")
    plot(results, a.out / "timestep.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
