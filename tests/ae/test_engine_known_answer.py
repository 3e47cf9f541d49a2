"""End to end: a bonded chain broken by the engine, written by the run store, analysed.

Four discs of radius R in a row on y = 0 (0, 1, 2, 3 at x = 0, 2R, 4R, 6R), bonds 0-1 and 2-3
unbreakable, 1-2 weak; the end discs are sent apart at ±v, undamped.  Bond 1-2 breaks in
tension: one crack, one event, source bodies 1 and 2.  What the catalog must hold, derived:

* Everything lies on the x axis (positions, velocities, contact normals), so every force and
  arm is along x and M = diag(M_xx, 0): eigenvalues (M_xx, 0), source type exactly +50 (a
  uniaxial dipole, docs/ae.md) and M0 = |M_xx| / sqrt 2 (eq 18).
* The broken bond is internal to the source (1 and 2 are both source bodies) and cancels, so
  M_xx(t) = Δ[F_10,x (c_01,x - x_c)] + Δ[F_23,x (c_23,x - x_c)]: the change, since the break
  step's force pass (bond 1-2 still intact there; so M(t_b) = 0), of the first moment of the
  force disc 1 exerts on disc 0 about the crack point x_c, likewise 2 on 3 (c: the contact
  points).  The test takes these forces and points from a second, identical run through
  ``Simulation.contacts()`` (not from the taps) at every step of the window.
* Released, disc 1 recoils toward 0 and the tension in 0-1 drops: ΔF_10,x < 0 at an arm < 0,
  so M_xx > 0 (an opening).
* Bond energy: a pure axial stretch, F̄n = k̄n Ā Δd, E = F̄n Δd / 2 with Δd the stretch of 1-2
  at the break (from the positions); Me = (log10 E - 4.8) / 1.5.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mcsflow.ae.run import analyse_run
from mcsflow.config.ae import AEConfig
from mcsflow.engine import DemState, Simulation
from mcsflow.io import RunStore
from mcsflow.materials import load_table

R = 1.0e-3
W = 300
CFG = AEConfig(window="steps", window_steps=40, cluster="contact")


def _chain() -> Simulation:
    st = DemState.from_arrays([0.0, 2 * R, 4 * R, 6 * R], [0.0] * 4, [R] * 4)
    sim = Simulation(st, load_table(), damping=0.0, window_max=W)
    sim.install_bonds([0, 1, 2], [1, 2, 3], [0.5] * 3, [1e30, 5e6, 1e30], [1e30] * 3)
    sim.dt = 0.1 * sim.critical_timestep()
    st.vx[0], st.vx[3] = -2.0, 2.0
    return sim


def _pair_force(c: dict[str, np.ndarray], i: int, j: int) -> tuple[float, float]:
    """(force on i from j along x, contact point x) of pair i < j from ``contacts()``."""
    k = np.flatnonzero((c["i"] == i) & (c["j"] == j))
    return (float(c["fx"][k[0]]), float(c["cx"][k[0]])) if k.size else (0.0, 0.0)


def test_engine_chain_event(tmp_path: Path) -> None:
    sim = _chain()
    sim.run(W * 40)
    cr = sim.drain_cracks(final=True)
    tp = sim.drain_taps(final=True)
    bt = sim.drain_body_taps(final=True)
    assert cr["bond"].tolist() == [1] and cr["mode"].tolist() == [1]
    path = tmp_path / "chain.zarr"
    store = RunStore.create(path, config_json=json.dumps({"ae": {}}), seed=0)
    store.set_group_attrs("ae_taps", window_max=W, timestep=sim.dt)
    store.cracks.append(cr)
    store.ae_taps.append(tp)
    store.ae_body_taps.append(bt)
    store.close(complete=True)
    ev = analyse_run(path, CFG, workers=0, write=False)

    # the same run again, one step at a time, reading the forces from contacts()
    sim2 = _chain()
    t_b = int(cr["step"][0])
    sim2.run(t_b)
    # reference: the forces of the break step's force pass (bond 1-2 still intact there; the
    # pairs 0-1 and 2-3 are not changed by its removal)
    ref = sim2.contacts()
    f10_ref, c01_ref = _pair_force(ref, 0, 1)  # 1 exerts on 0 = contacts()' force on 0 from 1
    f23_ref, c23_ref = _pair_force(ref, 2, 3)
    f23_ref = -f23_ref  # force 2 exerts on 3 = -(force on 2 from 3)
    s2 = sim2.state
    stretch = float(s2.x[2] - s2.x[1]) - 2 * R
    xc = float(cr["x"][0])
    mxx = []
    for t in range(t_b, t_b + W + 1):
        if t > t_b:
            sim2.run(1)
        c = sim2.contacts()
        f10, c01 = _pair_force(c, 0, 1)
        f23, c23 = _pair_force(c, 2, 3)
        mxx.append(
            f10 * (c01 - xc) - f10_ref * (c01_ref - xc) + (-f23) * (c23 - xc)
            - f23_ref * (c23_ref - xc)
        )  # fmt: skip
    mxx = np.asarray(mxx)

    assert ev.sizes["event"] == 1
    e = ev.isel(event=0)
    assert int(e.n_cracks) == 1 and int(e.n_tensile) == 1 and int(e.n_bodies) == 2
    assert int(e.start_step) == t_b and int(e.truncated) == 0
    end = int(e.end_step)
    win = mxx[: end - t_b + 1]
    k = int(np.argmax(np.abs(win)))
    assert int(e.peak_step) == t_b + k
    assert win[k] > 0.0  # an opening
    # float tolerance: the two computations sum the same forces in a different order
    assert float(e.mxx) == pytest.approx(win[k], rel=1e-9)
    assert float(e.m0) == pytest.approx(abs(win[k]) / np.sqrt(2.0), rel=1e-9)
    assert abs(float(e.mxy)) + abs(float(e.myx)) + abs(float(e.myy)) == 0.0
    assert float(e.source_type) == pytest.approx(50.0, abs=1e-9)
    # the window closed after the peak: the next step is lower (or it was never extended)
    assert end == int(e.nominal_end_step) or abs(mxx[end - t_b]) < abs(win[k])
    # energy of the broken bond from its stretch, and the energy magnitude
    energy = 0.5 * float(cr["fn"][0]) * stretch
    assert float(e.energy) == pytest.approx(energy, rel=1e-9)
    assert float(e.me) == pytest.approx((np.log10(energy) - 4.8) / 1.5, abs=1e-9)
