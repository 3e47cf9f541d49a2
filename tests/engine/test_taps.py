"""Crack rows and AE taps: content of the rows, contiguity, and no loss on buffer overflow."""

from __future__ import annotations

import numpy as np
import pytest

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


def _step_until_crack(sim: Simulation, limit: int = 20000) -> int:
    """Run one step at a time until the first bond breaks; returns that step."""
    for _ in range(limit):
        sim.run(1)
        if sum(sim.crack_counts()) > 0:
            return sim.step
    raise AssertionError("no bond broke")


def test_crystal_seed_crack_taps_the_whole_crystal(table: MaterialTable) -> None:
    """A crystal of three seeds (0, 1, 2; clump 0) in a row; free disc 3 bonded to seed 0 and
    pulled off; discs 4 and 5 bonded (unbreakable) to seeds 1 and 2; seed 2 rests on a wall.

    The crack's source bodies are disc 3 and the whole crystal (body 6 + 0 = 6), so at offset 0
    the taps hold (0, 3), (3, 0) and the other seeds' contacts (1, 4), (2, 5) and (2, wall 0);
    every one of them for offsets 0..W_max.
    """
    w = 6
    x = [0.0, 2 * R, 4 * R, -2 * R, 2 * R, 6 * R]
    y = [0.0, 0.0, 0.0, 0.0, 2 * R, 0.0]
    st = DemState.from_arrays(x, y, [R] * 6, clump=[0, 0, 0, -1, -1, -1])
    st.add_wall(3 * R, -0.98 * R, 5 * R, -0.98 * R, 0.0, 0.0)
    sim = Simulation(st, table, damping=0.0, window_max=w)
    sim.install_bonds([0, 1, 2], [3, 4, 5], [0.5] * 3, [4e6, 1e30, 1e30], [1e30] * 3)
    sim.dt = 0.1 * sim.critical_timestep()
    st.vx[3] = -3.0
    sim.run(3000)
    cr = sim.drain_cracks(final=True)
    tp = sim.drain_taps(final=True)
    assert cr["bond"].tolist() == [0]
    assert {int(cr["body_i"][0]), int(cr["body_j"][0])} == {6, 3}
    first = tp["crack"] == 0
    pairs = {(int(s), int(o)) for s, o in zip(tp["source"][first], tp["other"][first], strict=True)}
    assert pairs == {(0, 3), (3, 0), (1, 4), (2, 5), (2, -1)}
    for s, o in pairs:
        sel = first & (tp["source"] == s) & (tp["other"] == o)
        assert tp["offset"][sel].tolist() == list(range(w + 1)), (s, o)
    assert np.all(tp["body"][np.isin(tp["source"], [0, 1, 2])] == 6)
    assert np.all(tp["body"][tp["source"] == 3] == 3)
    assert np.all(tp["other_body"][tp["other"] == -1] == -1)
    assert np.all(tp["other_body"][tp["other"] == 0] == 6)
    # the wall pushes seed 2 up: a compressive contact force on the source, +y
    sel = first & (tp["source"] == 2) & (tp["other"] == -1) & (tp["offset"] == 0)
    assert float(tp["fy"][sel][0]) > 0.0 and float(tp["ref_fy"][sel][0]) > 0.0


def test_gap_closed_during_the_window_is_tapped(table: MaterialTable) -> None:
    """Discs 0, 1 bonded and pulled apart; after the break disc 2, a gap of 0.02 R left of
    disc 0, is sent toward it at 1 m/s relative.  The contact (0, 2) appears in the taps from
    the first step at which the two overlap (found by stepping and measuring the distance),
    with reference 0 and a force on disc 0 pushing it in +x; never at offset 0."""
    w = 400
    st = DemState.from_arrays([0.0, 2 * R, -2.02 * R], [0.0, 0.0, 0.0], [R, R, R])
    sim = Simulation(st, table, damping=0.0, window_max=w)
    sim.install_bonds([0], [1], [0.5], [4e6], [1e30])
    sim.dt = 0.1 * sim.critical_timestep()
    st.vx[1] = 3.0
    x0, x1 = float(st.x[0]), float(st.x[1])
    t_b = _step_until_crack(sim)
    # bond energy at failure: a pure axial stretch, so F̄n = k̄n Ā (d - d0) and E = F̄n (d - d0) / 2
    stretch = (float(st.x[1]) - float(st.x[0])) - (x1 - x0)
    st.vx[2] = float(st.vx[0]) + 1.0
    touch = None
    for _ in range(w):
        sim.run(1)
        if touch is None and float(st.x[0]) - float(st.x[2]) < 2 * R:
            touch = sim.step
    assert touch is not None and touch > t_b
    cr = sim.drain_cracks(final=True)
    tp = sim.drain_taps(final=True)
    assert cr["step"].tolist() == [t_b]
    assert float(cr["fs"][0]) == 0.0 and float(cr["moment"][0]) == 0.0
    assert float(cr["bond_energy"][0]) == pytest.approx(0.5 * cr["fn"][0] * stretch, rel=1e-9)
    sel = (tp["source"] == 0) & (tp["other"] == 2)
    offs = tp["offset"][sel]
    assert offs[0] == touch - t_b and offs.tolist() == list(range(touch - t_b, w + 1))
    assert np.all(tp["ref_fx"][sel] == 0.0) and np.all(tp["ref_fy"][sel] == 0.0)
    assert tp["fx"][sel][0] > 0.0
    assert not np.any(tp["source"] == 2)  # disc 2 is not a source body
