"""The standard bonded engine workload (issue 3 §8) and its timing.

N discs, radii in [0.8, 1.2]·r0 (r0 = 1 mm), every touching pair bonded (LPBM, unbreakable),
compressed between two wall platens moving toward each other at 0.05 m/s. Only the stepping is
timed. ``packing`` reads an ``x y r`` text file (``shared/peers/data/packing_N.txt``) and bonds
pairs closer than 1.05 (R_i + R_j), as the LAMMPS driver does (the radii are then shrunk
uniformly, by < 3 %, so that no pair starts overlapping: those packings were relaxed with a
much softer spring than Table 2's); without it a packing is made here
(a triangular lattice of pitch 2 r0 whose drawn radii are clipped so that no two discs overlap).
The discs are put in Morton order (``spatial_order``) and the bonds sorted by their discs (i,
then j), as the specimen builder leaves them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mcsflow.engine.simulation import Simulation, pairs_within
from mcsflow.engine.state import DemState, spatial_order
from mcsflow.errors import InputFileError, RunError
from mcsflow.materials import damping_from_quality, load_table

R0 = 1.0e-3
V_PLATEN = 0.05


@dataclass(frozen=True, slots=True)
class BenchResult:
    """Throughput of one benchmark run (particle-steps/s, contact-steps/s) and its checks."""

    n: int
    steps: int
    threads: int
    seconds: float
    particle_steps_per_s: float
    contact_steps_per_s: float
    contacts_per_particle: float
    bonds: int
    rebuilds: int

    def as_json(self) -> dict[str, float | int]:
        """The ``--json`` record of ``mcsflow bench engine``."""
        return {
            "n": self.n,
            "steps": self.steps,
            "threads": self.threads,
            "particle_steps_per_s": self.particle_steps_per_s,
            "contact_steps_per_s": self.contact_steps_per_s,
            "contacts_per_particle": self.contacts_per_particle,
        }


def read_packing(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read an ``x y r`` packing (lines starting with ``#`` ignored); returns float64 arrays."""
    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"--packing: no such file: {p}")
    try:
        a = np.loadtxt(p, comments="#", dtype=np.float64, ndmin=2)
    except ValueError as err:
        raise InputFileError(f"{p}: not an 'x y r' table: {err}") from None
    if a.shape[1] < 3 or a.shape[0] < 2 or np.any(a[:, 2] <= 0):
        raise InputFileError(f"{p}: need at least 2 rows of 'x y r' with r > 0")
    return a[:, 0].copy(), a[:, 1].copy(), a[:, 2].copy()


def make_packing(n: int, seed: int = 12345) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Triangular lattice of pitch 2 r0 (≈ square patch), radii U[0.8, 1.2] r0 clipped to avoid
    overlaps (greedy in disc order); returns x, y, r [m]."""
    rng = np.random.default_rng(seed)
    ncol = max(2, round(math.sqrt(n * math.sqrt(3.0) / 2.0)))
    nrow = math.ceil(n / ncol)
    k = np.arange(nrow * ncol)[:n]
    row, col = k // ncol, k % ncol
    a = 2.0 * R0
    x = (col + 0.5 * (row % 2)) * a
    y = row * a * math.sqrt(3.0) / 2.0
    r = rng.uniform(0.8, 1.2, n) * R0
    i, j = pairs_within(x, y, np.full(n, 0.5 * a), gap=0.01 * a)
    order = np.argsort(i * n + j)
    i, j = i[order], j[order]
    # greedy clipping: visit pairs by the larger index so each disc sees its earlier neighbours
    by_j = np.argsort(j, kind="stable")
    for q in by_j:
        lo, hi = i[q], j[q]
        d = math.hypot(x[hi] - x[lo], y[hi] - y[lo])
        if r[lo] + r[hi] > d:
            r[hi] = max(d - r[lo], 0.8 * R0 * 0.5)
    return x, y, r


def build_workload(
    n: int | None = None,
    packing: str | Path | None = None,
    threads: int = 0,
    seed: int = 12345,
) -> Simulation:
    """The bonded compression workload as a ready :class:`Simulation` (platens moving)."""
    if packing is not None:
        x, y, r = read_packing(packing)
        bi, bj = pairs_within(x, y, r, 0.0, 0.05)
    else:
        if n is None or n < 2:
            raise RunError("bench engine: --n must be at least 2")
        x, y, r = make_packing(n, seed)
        bi, bj = pairs_within(x, y, r, 0.0, 0.05)
    order = spatial_order(x, y, 2.4 * R0)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.shape[0])
    x, y, r = x[order], y[order], r[order]
    # bonds in the order of their discs along the curve (the pair search's order, i then j),
    # so the bond pass and the per-disc gather stream through neighbouring rows
    lo, hi = np.minimum(rank[bi], rank[bj]), np.maximum(rank[bi], rank[bj])
    by_disc = np.lexsort((hi, lo))
    bi, bj = lo[by_disc], hi[by_disc]
    # the peers' packings were relaxed with a 1500x softer spring and overlap by up to ~3 %:
    # shrink all radii uniformly so that no pair overlaps (the bonds keep the original set)
    d = np.hypot(x[bj] - x[bi], y[bj] - y[bi])
    worst = float(np.min(d / (r[bi] + r[bj]))) if d.size else 1.0
    if worst < 1.0:
        r = r * worst * (1.0 - 1e-9)
    table = load_table()
    state = DemState.from_arrays(x, y, r, density=2650.0, material=0)
    top = float(np.max(y + r))
    bot = float(np.min(y - r))
    x0 = float(np.min(x - r)) - 2 * R0
    x1 = float(np.max(x + r)) + 2 * R0
    state.add_wall(x0, top, x1, top, 0.0, -V_PLATEN)
    state.add_wall(x0, bot, x1, bot, 0.0, V_PLATEN)
    sim = Simulation(state, table, damping=damping_from_quality(100.0), threads=threads)
    k = bi.shape[0]
    sim.install_bonds(bi, bj, np.ones(k), np.full(k, 1e30), np.full(k, 1e30))
    sim.dt = 0.8 * sim.critical_timestep()
    return sim


def run_benchmark(
    n: int | None,
    steps: int,
    threads: int,
    packing: str | Path | None = None,
    warmup: int = 20,
) -> BenchResult:
    """Build the workload, warm up (compile), time ``steps`` steps and check the result."""
    sim = build_workload(n, packing, threads)
    nb = sim.state.n_bonds
    e0 = sim.kinetic_energy() + sim.strain_energy()
    sim.run(warmup)
    t0 = time.perf_counter()
    sim.run(steps)
    sec = time.perf_counter() - t0
    _check(sim, nb, e0)
    nd = sim.state.n_discs
    cpp = float(sim.contact_counts(walls=False).sum()) / 2.0 / nd
    return BenchResult(
        n=nd,
        steps=steps,
        threads=threads,
        seconds=sec,
        particle_steps_per_s=nd * steps / sec,
        contact_steps_per_s=cpp * nd * steps / sec,
        contacts_per_particle=cpp,
        bonds=nb,
        rebuilds=sim.n_rebuilds,
    )


def _check(sim: Simulation, nb: int, e0: float) -> None:
    s = sim.state
    if not (np.all(np.isfinite(s.x)) and np.all(np.isfinite(s.vx))):
        raise RunError("bench engine: non-finite positions or velocities")
    if int(np.sum(s.bond_state == 3)) != nb:
        raise RunError("bench engine: unbreakable bonds broke")
    if nb < s.n_discs:
        raise RunError(f"bench engine: only {nb} bonds for {s.n_discs} discs (packing too loose)")
    # energy bounded: initial elastic energy (packing overlaps) + an upper bound of the platen work
    e = sim.kinetic_energy() + sim.strain_energy()
    f = np.abs(sim.wall_forces()[:, 1]).sum()
    work = 2.0 * f * V_PLATEN * sim.time
    if not math.isfinite(e) or e > 1.1 * (e0 + work) + 1e-12:
        raise RunError(f"bench engine: energy {e:.3g} J exceeds its bound {e0 + work:.3g} J")


def taps_overhead(
    n: int = 10_000,
    steps: int = 500,
    threads: int = 2,
    packing: str | Path | None = None,
    prerun: int = 1500,
    window_max: int = 200,
    repeats: int = 3,
) -> dict[str, float]:
    """Cost of the AE taps on a break-heavy run: the same state stepped with taps on and off.

    Weak bonds (pb_ten ~ N(0.2, 0.05) MPa, pb_coh ~ N(0.3, 0.05) MPa) and platens at 0.5 m/s;
    after ``prerun`` steps cracks form continuously; the state is checkpointed and ``steps``
    steps are timed from it with and without taps (median of ``repeats``).
    """
    rng = np.random.default_rng(2024)
    sim = build_workload(n if packing is None else None, packing, threads)
    s = sim.state
    k = s.n_bonds
    s.bond_ten[:] = np.abs(rng.normal(0.2e6, 0.05e6, k))
    s.bond_coh[:] = np.abs(rng.normal(0.3e6, 0.05e6, k))
    s.wall_vy[:] = [-0.5, 0.5]
    sim._iv[L_TAPS_WMAX] = window_max
    sim.run(prerun)
    sim.drain_cracks(final=False)
    sim.drain_taps(final=False)
    ck = sim.get_state()
    table = sim.table
    out: dict[str, float] = {}
    times: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(repeats):  # interleaved: the machine's load drifts
        for taps in (True, False):
            d = {key: v.copy() for key, v in ck.items()}
            d["engine.iv"][L_TAPS_ON] = 1 if taps else 0
            run = Simulation.from_state(d, table, threads=threads)
            c0 = run.crack_counts()
            t0 = time.perf_counter()
            run.run(steps)
            times[taps].append(time.perf_counter() - t0)
            c1 = run.crack_counts()
            rows = run.drain_taps(final=True)["crack"].size
            key = "taps" if taps else "no_taps"
            out[f"{key}_cracks"] = float(sum(c1) - sum(c0))
            out[f"{key}_tap_rows"] = float(rows)
    out["taps_s"] = float(np.median(times[True]))
    out["no_taps_s"] = float(np.median(times[False]))
    out["overhead"] = out["taps_s"] / out["no_taps_s"] - 1.0
    out["n"] = float(s.n_discs)
    out["steps"] = float(steps)
    return out


L_TAPS_ON = 14  # kernels.layout.IV_TAPS_ON
L_TAPS_WMAX = 15  # kernels.layout.IV_WMAX
