"""Bit-for-bit determinism: repeated runs, thread counts, checkpoint + resume."""

from __future__ import annotations

import numpy as np

from mcsflow.engine import Simulation
from mcsflow.materials import MaterialTable
from tests.engine.helpers import bonded_specimen

STEPS = 1500


def _fingerprint(sim: Simulation) -> dict[str, np.ndarray]:
    s = sim.state
    out = {k: getattr(s, k).copy() for k in ("x", "y", "theta", "vx", "vy", "omega", "bond_fn",
                                              "bond_fs", "bond_m", "bond_state")}  # fmt: skip
    for k, v in sim.drain_cracks(final=True).items():
        out[f"crack.{k}"] = v
    for k, v in sim.drain_taps(final=True).items():
        out[f"tap.{k}"] = v
    out["walls"] = sim.wall_forces()
    return out


def _equal(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype, k
        assert a[k].tobytes() == b[k].tobytes(), k


def test_repeat_and_thread_count_bit_identical(table: MaterialTable) -> None:
    """Two runs, and 1 vs 2 threads, give identical bytes (breaks and taps included)."""
    runs = []
    for threads in (2, 2, 1):
        sim = bonded_specimen(table, threads=threads)
        sim.run(STEPS)
        runs.append(_fingerprint(sim))
    assert runs[0]["crack.step"].size > 10  # a break-heavy run
    assert runs[0]["tap.crack"].size > 0
    _equal(runs[0], runs[1])
    _equal(runs[0], runs[2])


def test_checkpoint_resume_bit_identical(table: MaterialTable) -> None:
    """get_state → from_state continues exactly like an uninterrupted run (incl. cracks)."""
    ref = bonded_specimen(table)
    ref.run(STEPS)
    a = _fingerprint(ref)

    sim = bonded_specimen(table)
    sim.run(STEPS // 3)
    cr1 = sim.drain_cracks()
    tp1 = sim.drain_taps()
    d = sim.get_state()
    del sim
    resumed = Simulation.from_state(d, table)
    resumed.run(STEPS - STEPS // 3)
    b = _fingerprint(resumed)
    for k, v in cr1.items():
        b[f"crack.{k}"] = np.concatenate([v, b[f"crack.{k}"]])
    for k, v in tp1.items():
        b[f"tap.{k}"] = np.concatenate([v, b[f"tap.{k}"]])
    _equal(a, b)


def test_checkpoint_with_int64_pairs_and_no_flags_resumes_bit_identical(
    table: MaterialTable,
) -> None:
    """A checkpoint in the older pair layout (int64 indices, no liveness flags) continues exactly
    like the current one."""
    sim = bonded_specimen(table)
    sim.run(STEPS // 3)
    sim.drain_cracks()
    sim.drain_taps()
    d = sim.get_state()
    assert d["pairs.pi"].dtype == np.int32 and "pairs.live" in d
    old = dict(d)
    for k in ("pairs.pi", "pairs.pj", "pairs.in_idx"):
        old[k] = d[k].astype(np.int64)
    del old["pairs.live"]
    runs = []
    for ck in (d, old):
        r = Simulation.from_state({k: v.copy() for k, v in ck.items()}, table)
        assert r.get_state()["pairs.in_idx"].dtype == np.int32
        r.run(STEPS // 3)
        runs.append(_fingerprint(r))
    assert runs[0]["crack.step"].size > 0
    _equal(runs[0], runs[1])


def test_block_splitting_does_not_change_results(table: MaterialTable) -> None:
    """run(1500) equals 1500 calls of run(1) (blocks end anywhere, state is all in arrays)."""
    a = bonded_specimen(table)
    a.run(STEPS)
    b = bonded_specimen(table)
    for _ in range(STEPS):
        b.run(1)
    _equal(_fingerprint(a), _fingerprint(b))
