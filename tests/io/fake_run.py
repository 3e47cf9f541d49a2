"""A stand-in for the run layer, used by the kill -9 / resume and live-reader tests.

A tiny deterministic "engine" (an 8-vector updated every step) drives the store API exactly as
the real run does: history rows, cracks with their contiguous ae_taps rows, snapshots,
checkpoints with engine state + extra, resume from the last checkpoint.

    python fake_run.py OUT --steps 300 --checkpoint-every 100 [--sleep S] [--hold-at 110,130]
                       [--resume]

``--hold-at``: after each listed step (its rows and any checkpoint written) print ``hold STEP``
and wait for a line on stdin, so a test acts at a known step on a machine of any speed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from mcsflow.io import RunStore

SNAPSHOT_AT = {30: "A", 100: "B"}


def engine_step(x: np.ndarray, step: int) -> np.ndarray:
    """The fake engine: a contracting map with a step-dependent forcing (deterministic)."""
    return 0.9 * x + np.sin(step + np.arange(x.size, dtype=np.float64))


def snapshot(store: RunStore, point: str, x: np.ndarray, step: int) -> None:
    n = x.size
    f = np.arange(n, dtype=np.float64)
    discs = {
        "x": x.copy(),
        "y": x[::-1].copy(),
        "r": np.abs(x) + 1.0,
        "rotation": f,
        "vx": f,
        "vy": -f,
        "omega": x * 2,
        "clump": np.full(n, -1, dtype=np.int64),
    }
    m = n // 2
    contacts = {
        "i": np.arange(m, dtype=np.int64),
        "j": np.arange(m, dtype=np.int64) + 1,
        "fx": x[:m].copy(),
        "fy": x[m:].copy(),
        "cx": x[:m] / 2,
        "cy": x[m:] / 2,
        "bonded": (np.arange(m) % 2).astype(np.int8),
    }
    store.write_snapshot(
        point,
        discs=discs,
        contacts=contacts,
        step=step,
        time=step * 1e-7,
        strain=float(x[0]),
        stress=float(x[1]),
    )


def run(
    out: Path,
    steps: int,
    every: int,
    pause: float,
    resume: bool,
    hold: frozenset[int] = frozenset(),
) -> None:
    if resume:
        store = RunStore.open_for_resume(out)
        ck = store.load_checkpoint()
    else:
        store = RunStore.create(
            out, config_json='{"fake": true}', seed=3, chunk_rows=32, shard_chunks={"ae_taps": 2}
        )
        store.set_group_attrs("ae_taps", window_max=4, timestep=1e-7)
        ck = None
    if ck is None:
        x, start, tensile = np.zeros(8), 0, 0
    else:
        x, start, tensile = ck.state["x"], ck.step, int(ck.extra["tensile"])
    print("ready", flush=True)
    for step in range(start + 1, steps + 1):
        x = engine_step(x, step)
        n_cracks = int(abs(x[0]) * 3) % 4
        if n_cracks:
            tensile += n_cracks
            k = np.arange(n_cracks, dtype=np.int64)
            taps_per = 3
            store.cracks.append(
                {
                    "step": np.full(n_cracks, step, dtype=np.int64),
                    "time": step * 1e-7 + k * 0.0,
                    "x": x[k],
                    "y": x[k + 1],
                    "bond": k + step,
                    "disc_i": k,
                    "disc_j": k + 1,
                    "body_i": k,
                    "body_j": k + 1,
                    "mode": np.ones(n_cracks, dtype=np.int8),
                    "bond_class": (k % 3).astype(np.int8),
                    "fn": x[k] * 2,
                    "fs": x[k] * 3,
                    "moment": x[k] * 4,
                    "bond_energy": x[k] ** 2,
                    "radius_i": np.abs(x[k]),
                    "radius_j": np.abs(x[k + 1]),
                    "shear_wave_speed": np.full(n_cracks, 1000.0),
                    "tap_start": store.ae_taps.total_rows + k * taps_per,
                    "tap_count": np.full(n_cracks, taps_per, dtype=np.int64),
                }
            )
            nt = n_cracks * taps_per
            t = np.arange(nt, dtype=np.int64)
            store.ae_taps.append(
                {
                    "crack": store.cracks.total_rows - n_cracks + t // taps_per,
                    "source": t % 8,
                    "body": t % 8,
                    "other": t % 3 - 1,
                    "other_body": t % 3 - 1,
                    "offset": (t % taps_per).astype(np.int32),
                    "fx": x[t % 8] * 1.5,
                    "fy": x[t % 8] * 2.5,
                    "cx": x[t % 8],
                    "cy": -x[t % 8],
                    "ref_fx": np.full(nt, x[2]),
                    "ref_fy": np.full(nt, x[3]),
                }
            )
        if step % 3 == 0:
            store.history.append(
                {
                    "step": np.array([step]),
                    "time": np.array([step * 1e-7]),
                    "strain": x[:1].copy(),
                    "stress": x[1:2].copy(),
                    "lateral_strain": x[2:3].copy(),
                    "wall_top": x[3:4].copy(),
                    "wall_bottom": x[4:5].copy(),
                    "cracks_tensile": np.array([tensile]),
                    "cracks_shear": np.array([0]),
                    "kinetic_energy": x[5:6] ** 2,
                    "strain_energy": x[6:7] ** 2,
                }
            )
        if step in SNAPSHOT_AT:
            snapshot(store, SNAPSHOT_AT[step], x, step)
        if step % every == 0:
            store.checkpoint(step, {"x": x}, {"tensile": tensile})
            print(f"checkpoint {step}", flush=True)
        print(f"step {step}", flush=True)
        if step in hold:
            print(f"hold {step}", flush=True)
            sys.stdin.readline()
        if pause:
            time.sleep(pause)
    snapshot(store, "final", x, steps)
    store.close(complete=True)
    print("done", flush=True)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("out", type=Path)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--checkpoint-every", type=int, default=100)
    p.add_argument("--sleep", type=float, default=0.0)
    p.add_argument("--hold-at", default="")
    p.add_argument("--resume", action="store_true")
    a = p.parse_args()
    hold = frozenset(int(s) for s in a.hold_at.split(",") if s)
    run(a.out, a.steps, a.checkpoint_every, a.sleep, a.resume, hold)
    return 0


if __name__ == "__main__":
    sys.exit(main())
