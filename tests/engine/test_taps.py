"""Crack rows and AE taps: the break-step contact rows, the body taps, contiguity, no loss on
buffer overflow or a save/restore.

Body-tap rows are checked against sums built here from ``Simulation.contacts()`` (the contact
list the snapshots use), not from the taps: for a body B (a free disc, or every member disc of
a clump) and its centre o, S = Σ F and T_ij = Σ F_i (c_j - o_j) over the contacts between a
member disc and anything outside B, F the force the member exerts (minus the force on it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.engine import BODY_TAP_COLUMNS, CRACK_COLUMNS, TAP_COLUMNS, DemState, Simulation
from mcsflow.materials import MaterialTable
from tests.engine.helpers import R, bonded_specimen


def _wall_point(sim: Simulation, d: int, w: int) -> tuple[float, float]:
    """Contact point of disc d with the straight wall w: R - overlap/2 toward the wall."""
    s = sim.state
    p = np.array([s.x[d], s.y[d]])
    a = np.array([s.wall_x0[w], s.wall_y0[w]])
    b = np.array([s.wall_x1[w], s.wall_y1[w]])
    u = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    q = a + u * (b - a)
    dist = float(np.linalg.norm(q - p))
    ov = float(s.radius[d]) - dist
    return tuple(p + (float(s.radius[d]) - 0.5 * ov) / dist * (q - p))  # type: ignore[return-value]


def body_sums(sim: Simulation, members: list[int], origin: tuple[float, float]) -> np.ndarray:
    """(Sx, Sy, Txx, Txy, Tyx, Tyy) of the body made of ``members`` about ``origin``."""
    c = sim.contacts()
    mem = set(members)
    out = np.zeros(6)
    cols = (c["i"], c["j"], c["fx"], c["fy"], c["cx"], c["cy"])
    for i, j, fx, fy, cx, cy in zip(*cols, strict=True):
        i, j = int(i), int(j)
        if j < 0:
            if i not in mem:
                continue
            f = -np.array([fx, fy])  # exerted on the wall
            cx, cy = _wall_point(sim, i, -1 - j)
        elif (i in mem) == (j in mem):
            continue  # not a contact of the body, or inside it
        elif i in mem:
            f = -np.array([fx, fy])
        else:
            f = np.array([fx, fy])  # force on j is -(fx, fy); j exerts +(fx, fy) on i
        r = np.array([cx - origin[0], cy - origin[1]])
        out[:2] += f
        out[2:] += np.outer(f, r).ravel()
    return out


def _row(bt: dict[str, np.ndarray], body: int, step: int) -> np.ndarray:
    k = np.flatnonzero((bt["body"] == body) & (bt["step"] == step))
    assert k.size == 1, (body, step, k)
    return np.array([bt[c][k[0]] for c in ("fx", "fy", "mxx", "mxy", "myx", "myy")])


def _close(got: np.ndarray, want: np.ndarray, scale: np.ndarray) -> None:
    """Equal up to float reordering: 1e-12 of the size of the terms summed."""
    assert np.all(np.abs(got - want) <= 1e-12 * scale + 1e-300), (got, want)


def _step_until_crack(sim: Simulation, limit: int = 20000) -> int:
    """Run one step at a time until the first bond breaks; returns that step."""
    for _ in range(limit):
        sim.run(1)
        if sum(sim.crack_counts()) > 0:
            return sim.step
    raise AssertionError("no bond broke")


def test_single_crack_taps(table: MaterialTable) -> None:
    """Three bonded discs in a row, disc 0 pulled off: one crack (0, 1).

    ``ae_taps``: one row per contact of the source discs at the break (offset 0): (0, 1),
    (1, 0), (1, 2); the reference of the broken contact is the bond force just before the break
    and its force after it 0.  ``ae_body_taps``: bodies 0 and 1 at every step of the break step
    .. + W_max, equal to the sums over ``contacts()``; body 0 has nothing left to push on.
    """
    w = 7
    st = DemState.from_arrays([0.0, 2 * R, 4 * R], [0.0, 0.0, 0.0], [R, R, R])
    sim = Simulation(st, table, damping=0.0, window_max=w)
    sim.install_bonds([0, 1], [1, 2], [0.5, 0.5], [4e6, 1e30], [1e30, 1e30])
    sim.dt = 0.1 * sim.critical_timestep()
    st.vx[:] = [-3.0, 0.0, 0.0]
    t_b = _step_until_crack(sim)
    want = {}
    for t in range(t_b, t_b + w + 3):
        if t > t_b:
            sim.run(1)
        want[t] = {b: body_sums(sim, [b], (float(st.x[b]), float(st.y[b]))) for b in (0, 1)}
    cr = sim.drain_cracks()
    tp = sim.drain_taps()
    bt = sim.drain_body_taps()
    assert set(cr) == set(CRACK_COLUMNS) and set(tp) == set(TAP_COLUMNS)
    assert set(bt) == set(BODY_TAP_COLUMNS)
    assert cr["bond"].tolist() == [0] and cr["step"].tolist() == [t_b]
    assert (cr["disc_i"][0], cr["disc_j"][0]) == (0, 1)
    assert cr["tap_count"][0] == 3 and cr["tap_start"][0] == 0
    assert tp["offset"].dtype == np.int32 and np.all(tp["offset"] == 0)
    pairs = sorted(zip(tp["source"].tolist(), tp["other"].tolist(), strict=True))
    assert pairs == [(0, 1), (1, 0), (1, 2)]
    sel = (tp["source"] == 1) & (tp["other"] == 0)
    assert np.allclose(tp["ref_fx"][sel], -cr["fn"][0], rtol=1e-12)
    assert np.all(tp["fx"][sel] == 0.0)
    # body taps: bodies 0 and 1, steps t_b .. t_b + w, nothing after
    assert bt["step"].tolist() == [t for t in range(t_b, t_b + w + 1) for _ in (0, 1)]
    assert bt["body"].tolist() == [0, 1] * (w + 1)
    assert np.all(bt["n_contacts"][bt["body"] == 0] == 0)
    assert np.all(bt["n_contacts"][bt["body"] == 1] == 1)  # the intact bond 1-2
    for t in range(t_b, t_b + w + 1):
        for b in (0, 1):
            got = _row(bt, b, t)
            scale = np.abs(want[t][b]) + 1e-3 * np.abs(want[t][b][:2]).max()
            _close(got, want[t][b], scale)
    assert _row(bt, 1, t_b)[0] != 0.0 and np.all(bt["fy"] == 0.0)  # all along x
    assert np.all(bt["x"][bt["body"] == 1] > 1.5 * R)


def test_buffer_overflow_loses_no_row(table: MaterialTable) -> None:
    """Tiny buffers force many early block ends and growths: rows identical to a large buffer."""
    big = bonded_specimen(table, window_max=15)
    small = bonded_specimen(table, window_max=15)
    small = Simulation.from_state(_shrink(small.get_state()), table)
    big.run(1200)
    small.run(1200)
    a = [big.drain_cracks(final=True), big.drain_taps(final=True), big.drain_body_taps()]
    b = [small.drain_cracks(final=True), small.drain_taps(final=True), small.drain_body_taps()]
    assert a[0]["step"].size > 20 and a[2]["step"].size > 100
    for x, y in zip(a, b, strict=True):
        for k in x:
            assert np.array_equal(x[k], y[k]), k
    a_c, a_t = a[0], a[1]
    # ragged index consistent with the tap rows
    assert np.array_equal(np.repeat(np.arange(a_c["step"].size), a_c["tap_count"]), a_t["crack"])
    assert a_c["tap_start"][0] == 0
    assert np.array_equal(a_c["tap_start"][1:], np.cumsum(a_c["tap_count"])[:-1])
    # body rows in step order, one per tapped body and step
    bt = a[2]
    key = bt["step"] * (1 << 20) + bt["body"]
    assert np.all(np.diff(key) > 0)


def test_saved_state_keeps_undrained_body_rows(table: MaterialTable) -> None:
    """Body-tap rows not yet drained at a save are in the saved state: a run saved and
    restored half way hands out the same rows as one run straight through."""
    one = bonded_specimen(table, window_max=15)
    two = bonded_specimen(table, window_max=15)
    one.run(900)
    two.run(450)
    part = two.drain_body_taps()
    two.run(150)  # rows written but not drained
    c0, t0 = two.drain_cracks(), two.drain_taps()
    two = Simulation.from_state(two.get_state(), table)
    two.run(300)
    got = {k: np.concatenate([part[k], v]) for k, v in two.drain_body_taps().items()}
    want = one.drain_body_taps()
    assert want["step"].size > 100 and part["step"].size > 0
    for k in want:
        assert np.array_equal(want[k], got[k]), k
    c1 = one.drain_cracks(final=True)
    c2 = two.drain_cracks(final=True)
    assert np.array_equal(c1["step"], np.concatenate([c0["step"], c2["step"]]))
    assert t0["crack"].size == c0["tap_count"].sum()


def _shrink(d: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The same checkpoint with the crack/tap buffers cut to a few rows (all empty at step 0)."""
    out = dict(d)
    for k in d:
        if k.startswith(("taps.c_", "taps.a_")):
            out[k] = d[k][:4]
        elif k.startswith(("taps.t_", "taps.u_")):
            out[k] = d[k][:16]
    return out


def test_crystal_seed_crack_taps_the_whole_crystal(table: MaterialTable) -> None:
    """A crystal of three seeds (0, 1, 2; clump 0) in a row; free disc 3 bonded to seed 0 and
    pulled off; discs 4 and 5 bonded (unbreakable) to seeds 1 and 2; seed 2 rests on a wall.

    The crack's source bodies are disc 3 and the whole crystal (body 6 + 0 = 6): at the break
    the taps hold (0, 3), (3, 0) and the other seeds' contacts (1, 4), (2, 5) and (2, wall 0);
    the body taps of body 6 sum the contacts of all three seeds (wall included, the contacts
    between seeds excluded) about the crystal's centre, at every step to W_max.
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
    t_b = _step_until_crack(sim)
    want, centre = {}, {}
    for t in range(t_b, t_b + w + 1):
        if t > t_b:
            sim.run(1)
        centre[t] = (float(st.clump_x[0]), float(st.clump_y[0]))
        want[t] = body_sums(sim, [0, 1, 2], centre[t])
    cr = sim.drain_cracks(final=True)
    tp = sim.drain_taps(final=True)
    bt = sim.drain_body_taps()
    assert cr["bond"].tolist() == [0]
    assert {int(cr["body_i"][0]), int(cr["body_j"][0])} == {6, 3}
    pairs = {(int(s), int(o)) for s, o in zip(tp["source"], tp["other"], strict=True)}
    assert pairs == {(0, 3), (3, 0), (1, 4), (2, 5), (2, -1)}
    assert np.all(tp["body"][np.isin(tp["source"], [0, 1, 2])] == 6)
    assert np.all(tp["body"][tp["source"] == 3] == 3)
    assert np.all(tp["other_body"][tp["other"] == -1] == -1)
    assert np.all(tp["other_body"][tp["other"] == 0] == 6)
    # the wall pushes seed 2 up: a compressive contact force on the source, +y
    sel = (tp["source"] == 2) & (tp["other"] == -1)
    assert float(tp["fy"][sel][0]) > 0.0 and float(tp["ref_fy"][sel][0]) > 0.0
    assert sorted(set(bt["body"].tolist())) == [3, 6]
    for t in range(t_b, t_b + w + 1):
        got = _row(bt, 6, t)
        _close(got, want[t], np.abs(want[t]) + 1e-3 * np.abs(want[t][:2]).max())
        k = np.flatnonzero((bt["body"] == 6) & (bt["step"] == t))[0]
        assert int(bt["n_contacts"][k]) == 3  # bonds 1-4, 2-5 and the wall
        assert (bt["x"][k], bt["y"][k]) == centre[t]  # the crystal's centre at that step


def test_gap_closed_during_the_window_is_tapped(table: MaterialTable) -> None:
    """Discs 0, 1 bonded and pulled apart; after the break disc 2, a gap of 0.02 R left of
    disc 0, is sent toward it at 1 m/s relative.  Body 0's taps are 0 until the first step at
    which 0 and 2 overlap (found by stepping and measuring the distance), and from then on the
    force 0 exerts on 2 (pushing it in -x) at the contact point, as ``contacts()`` gives."""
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
    want = {}
    for _ in range(w):
        sim.run(1)
        if touch is None and float(st.x[0]) - float(st.x[2]) < 2 * R:
            touch = sim.step
        want[sim.step] = body_sums(sim, [0], (float(st.x[0]), float(st.y[0])))
    assert touch is not None and touch > t_b
    cr = sim.drain_cracks(final=True)
    tp = sim.drain_taps(final=True)
    bt = sim.drain_body_taps()
    assert cr["step"].tolist() == [t_b]
    assert float(cr["fs"][0]) == 0.0 and float(cr["moment"][0]) == 0.0
    assert float(cr["bond_energy"][0]) == pytest.approx(0.5 * cr["fn"][0] * stretch, rel=1e-9)
    assert not np.any(tp["other"] == 2)  # not a contact at the break
    b0 = bt["body"] == 0
    steps = bt["step"][b0]
    assert steps.tolist() == list(range(t_b, t_b + w + 1))
    nc = bt["n_contacts"][b0]
    assert np.all(nc[steps < touch] == 0) and np.all(bt["fx"][b0][steps < touch] == 0.0)
    assert nc[steps == touch][0] == 1 and bt["fx"][b0][steps == touch][0] < 0.0
    for t in range(touch, t_b + w + 1):
        got = _row(bt, 0, t)
        _close(got, want[t], np.abs(want[t]) + 1e-3 * np.abs(want[t][:2]).max())
    assert not np.any(bt["body"] == 2)  # disc 2 is not a source body
    assert math.isfinite(float(bt["mxx"][b0][-1]))


def test_body_rows_do_not_depend_on_the_thread_count(table: MaterialTable) -> None:
    """The body taps are summed body by body in a fixed order: 1 and 2 threads give the same
    rows bit for bit."""
    one = bonded_specimen(table, window_max=15, threads=1)
    two = bonded_specimen(table, window_max=15, threads=2)
    one.run(700)
    two.run(700)
    a, b = one.drain_body_taps(), two.drain_body_taps()
    assert a["step"].size > 100
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_body_row_of_a_free_disc_is_minus_the_force_on_it(table: MaterialTable) -> None:
    """Every body tapped at once: a free disc's row force is minus the contact force on the
    disc (the force it exerts, Newton's third law), which the engine's per-disc gather sums in
    the same order: equal bit for bit."""
    from mcsflow.engine.kernels import layout as L
    from mcsflow.engine.kernels.body_taps import _body_rows

    sim = bonded_specimen(table, window_max=15, threads=2)
    sim.run(400)
    assert sum(sim.crack_counts()) > 0  # some bonds gone: pairs, bonds and walls all present
    n = sim.state.n_discs
    nslot = n + sim.state.n_clumps
    t = sim._taps
    t["s_body"][:nslot] = np.arange(nslot)
    t["s_until"][:nslot] = sim.step + 10
    t["b_slot"][:nslot] = np.arange(nslot)
    sim._iv[L.IV_NSLOT] = nslot
    base = int(sim._iv[L.IV_NBTAP])
    assert t["u_step"].shape[0] >= base + nslot
    _body_rows(*sim._bundles(), nslot, base, sim.step)
    rows = slice(base, base + nslot)
    free = np.flatnonzero(sim.state.clump < 0)
    assert np.array_equal(t["u_body"][rows], np.arange(nslot))
    assert np.count_nonzero(t["u_nc"][rows][free]) > 0.5 * free.size
    f = sim._disc_f
    assert np.array_equal(t["u_fx"][rows][free], -f["fx"][free])
    assert np.array_equal(t["u_fy"][rows][free], -f["fy"][free])
