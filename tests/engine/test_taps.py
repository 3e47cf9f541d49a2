"""Crack rows and AE taps: content of the rows, contiguity, and no loss on buffer overflow."""

from __future__ import annotations

import numpy as np

from mcsflow.engine import CRACK_COLUMNS, TAP_COLUMNS, DemState, Simulation
from mcsflow.materials import MaterialTable
from tests.engine.helpers import R, bonded_specimen


def test_single_crack_taps(table: MaterialTable) -> None:
    """Three bonded discs in a row pulled apart: one crack, taps of both source discs.

    Expect (contacts of i + contacts of j) × (W_max + 1) rows, offsets 0..W_max per contact,
    reference force of the broken contact = bond force on the source just before the break,
    and zero force on it after the break (surfaces apart, no linear tension).
    """
    w = 7
    st = DemState.from_arrays([0.0, 2 * R, 4 * R], [0.0, 0.0, 0.0], [R, R, R])
    sim = Simulation(st, table, damping=0.0, window_max=w)
    sim.install_bonds([0, 1], [1, 2], [0.5, 0.5], [4e6, 1e30], [1e30, 1e30])
    sim.dt = 0.1 * sim.critical_timestep()
    st.vx[:] = [-3.0, 0.0, 0.0]
    sim.run(3000)
    cr = sim.drain_cracks()
    tp = sim.drain_taps()
    assert set(cr) == set(CRACK_COLUMNS) and set(tp) == set(TAP_COLUMNS)
    assert cr["bond"].tolist() == [0] and cr["mode"].tolist() == [1]
    assert (cr["disc_i"][0], cr["disc_j"][0]) == (0, 1)
    # disc 0: one contact (disc 1); disc 1: two (discs 0 and 2)
    assert cr["tap_count"][0] == 3 * (w + 1) and cr["tap_start"][0] == 0
    assert tp["offset"].dtype == np.int32
    assert np.all(tp["crack"] == 0)
    for s, o in ((0, 1), (1, 0), (1, 2)):
        sel = (tp["source"] == s) & (tp["other"] == o)
        assert tp["offset"][sel].tolist() == list(range(w + 1))
    # reference force of the broken contact on disc 1: the bond force (tension pulls toward 0)
    sel = (tp["source"] == 1) & (tp["other"] == 0)
    assert np.allclose(tp["ref_fx"][sel], -cr["fn"][0], rtol=1e-12)
    assert np.all(tp["fx"][sel] == 0.0)
    # the intact bond 1-2 still carries force in the window; contact point between 1 and 2
    sel = (tp["source"] == 1) & (tp["other"] == 2)
    assert np.all(np.abs(tp["cx"][sel] - st.x[1]) < 1.5 * R)
    assert abs(cr["x"][0] - R) < 0.02 * R and cr["y"][0] == 0.0
    assert cr["shear_wave_speed"][0] > 0 and cr["radius_i"][0] == R


def test_buffer_overflow_loses_no_row(table: MaterialTable) -> None:
    """Tiny buffers force many early block ends and growths: rows identical to a large buffer."""
    big = bonded_specimen(table, window_max=15)
    small = bonded_specimen(table, window_max=15)
    small = Simulation.from_state(_shrink(small.get_state()), table)
    big.run(1200)
    small.run(1200)
    a_c, a_t = big.drain_cracks(final=True), big.drain_taps(final=True)
    b_c, b_t = small.drain_cracks(final=True), small.drain_taps(final=True)
    assert a_c["step"].size > 20
    for k in a_c:
        assert np.array_equal(a_c[k], b_c[k]), k
    for k in a_t:
        assert np.array_equal(a_t[k], b_t[k]), k
    # ragged index consistent with the tap rows
    assert np.array_equal(np.repeat(np.arange(a_c["step"].size), a_c["tap_count"]), a_t["crack"])
    assert a_c["tap_start"][0] == 0
    assert np.array_equal(a_c["tap_start"][1:], np.cumsum(a_c["tap_count"])[:-1])


def _shrink(d: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The same checkpoint with the crack/tap buffers cut to a few rows (all empty at step 0)."""
    out = dict(d)
    for k in d:
        if k.startswith("taps."):
            out[k] = d[k][:4] if k.startswith("taps.c_") or k.startswith("taps.a_") else d[k][:16]
    return out
