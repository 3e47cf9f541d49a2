"""Engine throughput beside the LAMMPS BPM peer, on identical discs, in one command.

usage: python benchmarks/bench_engine.py [--n 40000] [--steps 1000] [--threads 2] [--repeats 3]
       [--rounds 1] [--no-peer]

Each round runs ``mcsflow bench engine --packing shared/peers/data/packing_N.txt --json``
``repeats`` times (median), then ``shared/peers/lammps/run_bpm.sh N threads steps`` once if it
exists, and prints both figures and their ratio. With ``--rounds R`` the rounds are interleaved
in one command and the last lines give the medians over the rounds (mcsflow, LAMMPS, ratio): on
a shared machine the ratio of one round swings by more than most changes being measured. The
engine benchmark checks its own result (finite state, no broken bond, bounded energy) and fails
otherwise.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

SHARED = Path(__file__).resolve().parents[2] / "shared"
PEER = SHARED / "peers" / "lammps" / "run_bpm.sh"


def ours(n: int, steps: int, threads: int) -> dict[str, float]:
    """One engine run through the CLI (a fresh process: compile time is excluded by warm-up)."""
    packing = SHARED / "peers" / "data" / f"packing_{n}.txt"
    cmd = [sys.executable, "-m", "mcsflow.cli", "bench", "engine", "--steps", str(steps),
           "--threads", str(threads), "--json"]  # fmt: skip
    cmd += ["--packing", str(packing)] if packing.is_file() else ["--n", str(n)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def peer(n: int, steps: int, threads: int) -> float | None:
    """LAMMPS BPM particle-steps/s (last line of the driver), or None if unavailable."""
    if not PEER.is_file():
        return None
    res = subprocess.run(
        ["bash", str(PEER), str(n), str(threads), str(steps)], capture_output=True, text=True
    )
    if res.returncode != 0:
        print(f"peer failed: {res.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
        return None
    return float(res.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40_000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--no-peer", action="store_true")
    a = ap.parse_args()
    if a.repeats < 1 or a.rounds < 1:
        print("bench_engine: --repeats and --rounds must be at least 1", file=sys.stderr)
        return 2
    rounds = [one_round(a) for _ in range(a.rounds)]
    if a.rounds > 1:
        ours_med = statistics.median(r[0] for r in rounds)
        print(f"mcsflow, median of {a.rounds} rounds: {ours_med:.4g} particle-steps/s")
        pairs = [(o, p) for o, p in rounds if p is not None]
        if pairs:
            lmp_med = statistics.median(p for _, p in pairs)
            ratio = statistics.median(o / p for o, p in pairs)
            print(f"lammps bpm, median of {len(pairs)} rounds: {lmp_med:.4g} particle-steps/s")
            print(f"ratio mcsflow/lammps, median of the rounds' ratios: {ratio:.2f}")
    return 0


def one_round(a: argparse.Namespace) -> tuple[float, float | None]:
    """One round: ``repeats`` engine runs (median), then the peer once; prints and returns both."""
    runs = [ours(a.n, a.steps, a.threads) for _ in range(a.repeats)]
    med = statistics.median(r["particle_steps_per_s"] for r in runs)
    cmed = statistics.median(r["contact_steps_per_s"] for r in runs)
    rec = {**runs[-1], "particle_steps_per_s": med, "contact_steps_per_s": cmed}
    print(json.dumps({**rec, "repeats": a.repeats}))
    cpp = runs[-1]["contacts_per_particle"]
    print(
        f"mcsflow: {med:.4g} particle-steps/s (median of {a.repeats}), N={a.n}, "
        f"threads={a.threads}, {cpp:.3f} contacts/particle"
    )
    lmp = None if a.no_peer else peer(a.n, a.steps, a.threads)
    if lmp is not None:
        print(f"lammps bpm: {lmp:.4g} particle-steps/s, ratio mcsflow/lammps = {med / lmp:.2f}")
    return med, lmp


if __name__ == "__main__":
    raise SystemExit(main())
