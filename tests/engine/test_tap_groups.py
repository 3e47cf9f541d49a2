"""How long the body taps run with ``ae_taps = "event"`` (``Simulation.set_tap_rule``).

Known answers from the grouping rule (docs/ae.md "How long a body is tapped"): a crack's
bodies are tapped through step + tap_steps of its bond; a crack that the ``[ae]`` rule clusters
with a live group (its nominal end max(step + d) not passed) joins it, and every body of the
group is tapped through max over the group's cracks of step + tap_steps, at most W_max after
the body's latest crack.  The break steps are found by stepping; the expected row ranges are
built from them and the rule, not from the taps.
"""

from __future__ import annotations

import numpy as np
import pytest

from mcsflow.engine import DemState, Simulation
from mcsflow.engine.kernels import layout as L
from mcsflow.materials import MaterialTable
from tests.engine.helpers import R


def _steps_of(bt: dict[str, np.ndarray], body: int) -> list[int]:
    return bt["step"][bt["body"] == body].tolist()


def _pull_off(table: MaterialTable, wmax: int) -> Simulation:
    """Discs 0, 1, 2 in a row, bonds (0, 1) breakable and (1, 2) not; disc 0 pulled off."""
    st = DemState.from_arrays([0.0, 2 * R, 4 * R], [0.0, 0.0, 0.0], [R, R, R])
    sim = Simulation(st, table, damping=0.0, window_max=wmax)
    sim.install_bonds([0, 1], [1, 2], [0.5, 0.5], [4e6, 1e30], [1e30, 1e30])
    sim.dt = 0.1 * sim.critical_timestep()
    st.vx[:] = [-3.0, 0.0, 0.0]
    return sim


def _chain(table: MaterialTable, wmax: int) -> Simulation:
    """Discs 0-1-2-3 in a row, bonds (0, 1) and (2, 3) breakable, (1, 2) not; discs 0 and 3
    pulled outward, bond (2, 3) stronger: it breaks after (0, 1)."""
    x = [0.0, 2 * R, 4 * R, 6 * R]
    st = DemState.from_arrays(x, [0.0] * 4, [R] * 4)
    sim = Simulation(st, table, damping=0.0, window_max=wmax)
    sim.install_bonds([0, 1, 2], [1, 2, 3], [0.5] * 3, [4e6, 1e30, 5e6], [1e30] * 3)
    sim.dt = 0.1 * sim.critical_timestep()
    st.vx[:] = [-3.0, 0.0, 0.0, 3.0]
    return sim


def _event_rule(sim: Simulation, dur: list[int], tap: list[int], cluster: str) -> None:
    sim.set_tap_rule(
        "event",
        durations=np.array(dur),
        tap_steps=np.array(tap),
        radii=np.full(len(dur), R),
        cluster=cluster,
    )


def _run_to_cracks(sim: Simulation, n: int, limit: int = 20000) -> None:
    for _ in range(limit):
        sim.run(1)
        if sum(sim.crack_counts()) >= n:
            return
    raise AssertionError("bonds did not break")


def test_isolated_crack_bodies_stop_at_step_plus_tap(table: MaterialTable) -> None:
    """One crack (0, 1) at t_b, tap_steps 9 (window 5), W_max 50: bodies 0 and 1 have rows at
    t_b .. t_b + 9 and none after; with ``window_max`` taps, t_b .. t_b + 50."""
    ends = {}
    for rule in ("event", "window_max"):
        sim = _pull_off(table, 50)
        if rule == "event":
            _event_rule(sim, [5, 5], [9, 9], "contact")
        assert sim.tap_rule == rule
        _run_to_cracks(sim, 1)
        t_b = sim.step
        sim.run(80)
        bt = sim.drain_body_taps()
        assert sim.drain_cracks(final=True)["step"].tolist() == [t_b]
        for b in (0, 1):
            assert _steps_of(bt, b) == list(range(t_b, _steps_of(bt, b)[-1] + 1))
        assert set(bt["body"].tolist()) == {0, 1}
        ends[rule] = _steps_of(bt, 0)[-1] - t_b
    assert ends == {"event": 9, "window_max": 50}


@pytest.mark.parametrize(("cluster", "joined"), [("contact", True), ("shared_disc", False)])
def test_chain_of_cracks_keeps_the_first_bodies_tapped(
    table: MaterialTable, cluster: str, joined: bool
) -> None:
    """Crack A (bond 0-1) at t_A, crack B (bond 2-3) at t_B, t_A < t_B <= t_A + d_A.  Disc 2 is
    in A's contact ring (bonded to 1), so the contact rule clusters B with A: bodies 0 and 1
    stay tapped through t_B + tap_B (the group's end), 2 and 3 from t_B through t_B + tap_B.
    Under ``shared_disc`` B shares no body with A: 0 and 1 stop at t_A + tap_A."""
    d, tap = 400, 400
    sim = _chain(table, 5000)
    _event_rule(sim, [d, d, d], [tap, tap, tap], cluster)
    _run_to_cracks(sim, 2)
    cr = sim.drain_cracks(final=True)
    assert cr["bond"].tolist() == [0, 2]
    t_a, t_b = (int(t) for t in cr["step"])
    assert t_a < t_b <= t_a + d  # a chain: B while A's group is open
    sim.run(t_b + tap + 30 - sim.step)
    bt = sim.drain_body_taps()
    end_a = t_b + tap if joined else t_a + tap
    for b in (0, 1):
        assert _steps_of(bt, b) == list(range(t_a, end_a + 1)), b
    for b in (2, 3):
        assert _steps_of(bt, b) == list(range(t_b, t_b + tap + 1)), b


def test_group_end_capped_at_window_max_after_the_latest_crack(table: MaterialTable) -> None:
    """The same chain with W_max smaller than the group's end: bodies 0 and 1 (latest crack
    t_A) stop at t_A + W_max, bodies 2 and 3 at t_B + W_max."""
    sim = _chain(table, 60)
    _event_rule(sim, [60, 60, 60], [60, 60, 60], "contact")
    _run_to_cracks(sim, 2)
    cr = sim.drain_cracks(final=True)
    t_a, t_b = (int(t) for t in cr["step"])
    assert t_a < t_b <= t_a + 60
    sim.run(t_b + 100 - sim.step)
    bt = sim.drain_body_taps()
    assert _steps_of(bt, 0) == list(range(t_a, t_a + 61))
    assert _steps_of(bt, 3) == list(range(t_b, t_b + 61))


def test_saved_state_continues_a_group_bit_for_bit(table: MaterialTable) -> None:
    """Saved and restored between the two cracks of the chain: the same rows as straight on."""
    one = _chain(table, 5000)
    two = _chain(table, 5000)
    for s in (one, two):
        _event_rule(s, [400, 400, 400], [400, 400, 400], "contact")
    _run_to_cracks(two, 1)
    part = two.drain_body_taps()
    two = Simulation.from_state(two.get_state(), table)
    assert two.tap_rule == "event"
    two.run(1200 - two.step)
    one.run(1200)
    got = {k: np.concatenate([part[k], v]) for k, v in two.drain_body_taps().items()}
    want = one.drain_body_taps()
    assert len(set(one.drain_cracks(final=True)["step"].tolist())) == 2
    for k in want:
        assert np.array_equal(want[k], got[k]), k


def test_checkpoint_without_tap_groups_resumes_with_window_max(table: MaterialTable) -> None:
    """A state saved before the tap-group arrays existed (no ``taps.b_group`` ..., a shorter
    ``engine.iv``) resumes with the fixed W_max rule, as a window_max run."""
    one = _pull_off(table, 30)
    two = _pull_off(table, 30)
    one.run(10)
    two.run(10)
    old = {k: v for k, v in two.get_state().items() if not k.startswith(("taps.b_g", "taps.g_"))}
    old = {k: v for k, v in old.items() if not k.startswith(("taps.b_r", "taps.b_l", "taps.k_"))}
    old["engine.iv"] = old["engine.iv"][: L.IV_NEED_U + 1]
    old["engine.fp"] = old["engine.fp"][: L.FP_GROWN + 1]
    two = Simulation.from_state(old, table)
    assert two.tap_rule == "window_max"
    one.run(2000)
    two.run(2000)
    a, b = one.drain_body_taps(), two.drain_body_taps()
    assert a["step"].size > 0
    for k in a:
        assert np.array_equal(a[k], b[k]), k
