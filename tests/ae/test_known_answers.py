"""Known-answer stores: double couple, opening, source types, windows, de-duplication, energy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mcsflow.ae.run import analyse_run
from mcsflow.ae.synthetic import StoreBuilder
from mcsflow.config.ae import AEConfig
from mcsflow.errors import InputFileError

from ._stores import contact, four_contacts, single_crack_store

STEPS = AEConfig(window="steps", window_steps=20, cluster="shared_disc")


def test_pure_shear_couple_gives_plus_minus_m0(tmp_path: Path) -> None:
    m0 = single_crack_store(tmp_path / "s.zarr", "shear")
    ev = analyse_run(tmp_path / "s.zarr", STEPS, workers=0)
    assert ev.sizes["event"] == 1
    e = ev.isel(event=0)
    # double couple: m1 = +M0, m2 = -M0, M0 = 2fa (eq 18), no isotropic part
    assert float(e.m1) == pytest.approx(m0, rel=1e-12)
    assert float(e.m2) == pytest.approx(-m0, rel=1e-12)
    assert float(e.m0) == pytest.approx(m0, rel=1e-12)
    assert float(e.mw) == pytest.approx(2.0 / 3.0 * np.log10(m0) - 6.0, abs=1e-12)
    assert abs(float(e.source_type)) < 1e-9
    assert float(e.antisym_ratio) < 1e-12
    assert float(e.mxy) == pytest.approx(m0, rel=1e-12)
    assert float(e.myx) == pytest.approx(m0, rel=1e-12)
    assert abs(float(e.mxx)) < 1e-12 * m0
    assert int(e.n_shear) == 1 and int(e.n_tensile) == 0
    # 4 ring contacts + the broken bond seen from each of its two source bodies (they cancel)
    assert int(e.n_contacts) == 6
    assert int(e.n_bodies) == 2 and int(e.truncated) == 0


@pytest.mark.parametrize(("kind", "sign"), [("open", 1.0), ("close", -1.0)])
def test_pure_opening_is_isotropic(tmp_path: Path, kind: str, sign: float) -> None:
    m0 = single_crack_store(tmp_path / "o.zarr", kind)
    e = analyse_run(tmp_path / "o.zarr", STEPS, workers=0).isel(event=0)
    assert float(e.m1) == pytest.approx(sign * m0, rel=1e-12)
    assert float(e.m2) == pytest.approx(sign * m0, rel=1e-12)
    # isotropic M = ±2fa I: sum m² / 2 = (2fa)², so M0 = 2fa
    assert float(e.m0) == pytest.approx(m0, rel=1e-12)
    assert float(e.source_type) == pytest.approx(100.0 * sign, abs=1e-9)
    assert abs(float(e.mxy)) < 1e-12 * m0


def test_uniaxial_tensile_dipole_has_source_type_50(tmp_path: Path) -> None:
    """M = diag(2fa, 0): 100 tr / (|tr| + |m1 - tr/2| + |m2 - tr/2|) = 100 · 2fa / 4fa = 50."""
    m = single_crack_store(tmp_path / "u.zarr", "uniaxial")
    e = analyse_run(tmp_path / "u.zarr", STEPS, workers=0).isel(event=0)
    assert float(e.m1) == pytest.approx(m, rel=1e-12)
    assert abs(float(e.m2)) < 1e-12 * m
    assert float(e.m0) == pytest.approx(m / np.sqrt(2.0), rel=1e-12)  # eq 18: sqrt(m²/2)
    assert float(e.source_type) == pytest.approx(50.0, abs=1e-9)


def test_rising_moment_extends_the_window_and_flags_the_cut(tmp_path: Path) -> None:
    """A ramp rising to offset W: a window of W steps peaks on its last recorded step, so the
    window cannot close (no lower value after the peak) and is cut by W_max; a shorter nominal
    window is extended to the same step.  M0 there is the full 2fa (sheared ramp)."""
    w = 16
    m0 = single_crack_store(tmp_path / "w.zarr", "shear", w=w, ramp=True)
    for nominal in (w, w - 1, 3):
        cfg = STEPS.model_copy(update={"window_steps": nominal})
        e = analyse_run(tmp_path / "w.zarr", cfg, workers=0).isel(event=0)
        assert int(e.nominal_end_step) == 1000 + nominal
        assert int(e.end_step) == 1000 + w
        assert int(e.peak_step) == 1000 + w
        assert int(e.truncated) == 1  # cut by W_max
        assert float(e.m0) == pytest.approx(m0, rel=1e-12)
        assert float(e.held_fraction) == 0.0
        assert float(e.peak_time) == pytest.approx((1000 + w) * 1e-8, rel=1e-12)
    too_long = STEPS.model_copy(update={"window_steps": w + 1})
    with pytest.raises(InputFileError, match=r"ae\.window_steps: .*window_max = 16"):
        analyse_run(tmp_path / "w.zarr", too_long, workers=0)


def _peaked_shear_store(path: Path, w: int, p: int, *, last: int | None = None) -> float:
    """Double couple whose exerted forces grow linearly to offset p, then fall at the same rate:
    M0(offset) = 2fa · (1 - |offset - p| / p); returns 2fa."""
    a, f = 1e-4, 250.0
    g = 1.0 - np.abs(np.arange(w + 1) - p) / p
    cs = four_contacts(1, a, f, "shear", w)
    for c in cs:
        change = c.ref - c.force[0]  # the constant exerted change of the contact
        c.force = c.ref - g[:, None] * change[None, :]
    b = StoreBuilder(window_max=w, timestep=1e-8)
    b.add_crack(500, 0.0, 0.0, 1, 2, cs, mode=2, last=last)
    b.write(path)
    return 2.0 * f * a


def test_peak_inside_the_window_when_forces_grow_past_t_d(tmp_path: Path) -> None:
    """Nominal window d = 5 steps, forces keep growing to offset p = 12: the window is extended
    to offset 13 (first value below the maximum); the peak 2fa at offset 12 is inside it."""
    w, d, p = 30, 5, 12
    m0 = _peaked_shear_store(tmp_path / "p.zarr", w, p)
    cfg = AEConfig(window="steps", window_steps=d, cluster="shared_disc")
    e = analyse_run(tmp_path / "p.zarr", cfg, workers=0).isel(event=0)
    assert int(e.nominal_end_step) == 500 + d
    assert int(e.peak_step) == 500 + p
    assert int(e.end_step) == 500 + p + 1
    assert int(e.truncated) == 0
    assert float(e.m0) == pytest.approx(m0, rel=1e-12)
    # a nominal window past the peak is not changed: the peak is already inside
    cfg = cfg.model_copy(update={"window_steps": 20})
    e = analyse_run(tmp_path / "p.zarr", cfg, workers=0).isel(event=0)
    assert int(e.end_step) == 520 and int(e.peak_step) == 500 + p and int(e.truncated) == 0


def test_event_cut_by_the_end_of_the_run_is_flagged(tmp_path: Path) -> None:
    """Taps that stop at offset 8 (end of the run) before the peak at 12: truncated = 2, the
    window ends at the last recorded step and M0 there is the lower bound 2fa · 8 / 12."""
    w, p, last = 30, 12, 8
    m0 = _peaked_shear_store(tmp_path / "c.zarr", w, p, last=last)
    cfg = AEConfig(window="steps", window_steps=5, cluster="shared_disc")
    ev = analyse_run(tmp_path / "c.zarr", cfg, workers=0)
    e = ev.isel(event=0)
    assert int(e.truncated) == 2
    assert int(e.end_step) == 500 + last and int(e.peak_step) == 500 + last
    assert float(e.m0) == pytest.approx(m0 * last / p, rel=1e-12)
    assert ev.attrs["n_truncated_run_end"] == 1 and ev.attrs["n_truncated_window_max"] == 0


def test_shear_wave_window_exactly_w_max(tmp_path: Path) -> None:
    """t_d = 2 R_max / (0.5 V_s) equal to W_max steps is accepted; a larger radius is refused."""
    w, dt, vs = 20, 1e-8, 500.0
    r = w * dt * 0.5 * vs / 2.0  # t_d = w dt exactly
    for radius, ok in ((r, True), (r * 1.1, False)):
        b = StoreBuilder(window_max=w, timestep=dt)
        cs = [contact(1, 5, (1e-4, 0.0), (1.0, 0.0), w)]
        b.add_crack(10, 0.0, 0.0, 1, 2, cs, radius_i=radius, radius_j=0.5 * r, shear_wave_speed=vs)
        path = tmp_path / f"sw{ok}.zarr"
        b.write(path)
        cfg = AEConfig(window="shear_wave")
        if ok:
            ev = analyse_run(path, cfg, workers=0)
            assert int(ev.end_step[0]) == 10 + w
        else:
            with pytest.raises(InputFileError, match="window_max = 20"):
                analyse_run(path, cfg, workers=0)


def test_shared_contact_counted_once_with_first_reference(tmp_path: Path) -> None:
    """Two cracks of one event tap the same contact; it counts once, ΔF from the first ref.

    Crack A (discs 1, 2) at step 0 and x = -b; crack B (discs 2, 3) at step 5 and x = +b, so the
    event centre is the origin.  Contact (2, 20) at (0, a) changes its exerted x-force linearly
    from its value before A: g · (t + 1) / 10 for t = 0..15 (both cracks record it).  Every other
    contact is constant, so only this one contributes: M_xy(t) = g ((t + 1) / 10) a.  The
    window is cut at step 10, the last step crack A has taps for (W_max = 10).
    """
    w, a, b_, g = 10, 2e-4, 1e-4, 300.0
    fa_ref = (50.0, -20.0)  # force on disc 2 from contact (2, 20) just before A

    def track(start: int) -> np.ndarray:
        t = np.arange(start, start + w + 1)
        return np.stack([fa_ref[0] - g * t / 10.0, np.full(t.size, fa_ref[1])], axis=1)

    def c220(start: int) -> object:
        c = contact(2, 20, (0.0, a), (0.0, 0.0), w)
        c.force = track(start)
        before = track(start - 1)[0]
        c.ref = (float(before[0]), float(before[1]))
        return c

    builder = StoreBuilder(window_max=w, timestep=1e-8)
    const = {"ref": (10.0, 10.0)}
    ca = [
        c220(0),
        contact(1, 2, (-b_, 0.0), (0.0, 0.0), w, **const),
        contact(2, 1, (-b_, 0.0), (0.0, 0.0), w, ref=(-10.0, -10.0)),
        contact(2, 3, (b_, 0.0), (0.0, 0.0), w, **const),
        contact(1, 11, (-3e-4, 0.0), (0.0, 0.0), w, **const),
    ]
    cb = [
        c220(5),
        contact(2, 1, (-b_, 0.0), (0.0, 0.0), w, ref=(-10.0, -10.0)),
        contact(2, 3, (b_, 0.0), (0.0, 0.0), w, **const),
        contact(3, 2, (b_, 0.0), (0.0, 0.0), w, ref=(-10.0, -10.0)),
        contact(3, 30, (3e-4, 0.0), (0.0, 0.0), w, ref=(77.0, -5.0)),
    ]
    builder.add_crack(0, -b_, 0.0, 1, 2, ca, bond_energy=1e-6)
    builder.add_crack(5, b_, 0.0, 2, 3, cb, bond_energy=3e-6)
    builder.write(tmp_path / "d.zarr")
    cfg = AEConfig(window="steps", window_steps=w, cluster="shared_disc")
    ev = analyse_run(tmp_path / "d.zarr", cfg, workers=0)
    assert ev.sizes["event"] == 1
    e = ev.isel(event=0)
    assert int(e.n_cracks) == 2 and int(e.start_step) == 0 and int(e.nominal_end_step) == 15
    assert int(e.n_bodies) == 3
    # distinct (source, other): (2,20), (1,2), (2,1), (2,3), (3,2), (1,11), (3,30)
    assert int(e.n_contacts) == 7
    # rising to the last step crack A has taps for (10 = 0 + W_max): cut there, flag 1.
    # Exerted change of (2, 20) at t = 10 since before A (t = -1) is +1.1 g along x, R = (0, a);
    # with the reference of B (t = 4) it would be 0.6 g, counted twice 1.7 g
    assert int(e.end_step) == 10 and int(e.peak_step) == 10 and int(e.truncated) == 1
    assert float(e.mxy) == pytest.approx(1.1 * g * a, rel=1e-12)
    assert float(e.m0) == pytest.approx(1.1 * g * a / 2.0, rel=1e-12)  # sym part: ±(M_xy/2)
    assert float(e.antisym_ratio) == pytest.approx(0.5, rel=1e-12)  # |M_xy - 0| / 2 / |M_xy|
    assert float(e.held_fraction) == 0.0
    assert list(ev.member_crack.values) == [0, 1]
    # energy: the sum of the two bonds' strain energies, Me = (log10 E - 4.8) / 1.5
    assert float(e.energy) == pytest.approx(4e-6, rel=1e-12)
    assert float(e.me) == pytest.approx((np.log10(4e-6) - 4.8) / 1.5, abs=1e-12)


def test_contact_formed_during_the_window_enters_from_its_first_row(tmp_path: Path) -> None:
    """Disc 1 closes a gap with disc 40 at offset 4 (reference 0, no force before): the force
    then on disc 1 is (-q, 0) at (a, 0), so it exerts (+q, 0) there: M_xx = q a from offset 4.
    Nothing else changes, so M0 = q a / sqrt(2) (one eigenvalue q a)."""
    w, q, a = 12, 80.0, 1.5e-4
    new = contact(1, 40, (a, 0.0), (q, 0.0), w, ref=(0.0, 0.0))
    new.start = 4
    cs = [
        contact(1, 2, (0.0, 0.0), (-400.0, 0.0), w, ref=(400.0, 0.0)),
        contact(2, 1, (0.0, 0.0), (400.0, 0.0), w, ref=(-400.0, 0.0)),
        new,
    ]
    b = StoreBuilder(window_max=w, timestep=1e-8)
    b.add_crack(0, 0.0, 0.0, 1, 2, cs)
    b.write(tmp_path / "n.zarr")
    cfg = AEConfig(window="steps", window_steps=6, cluster="shared_disc")
    e = analyse_run(tmp_path / "n.zarr", cfg, workers=0).isel(event=0)
    assert float(e.mxx) == pytest.approx(q * a, rel=1e-12)
    assert float(e.m0) == pytest.approx(q * a / np.sqrt(2.0), rel=1e-12)
    assert int(e.peak_step) == 4 and int(e.end_step) == 6 and int(e.truncated) == 0
    assert int(e.n_contacts) == 3


def test_internal_contacts_cancel(tmp_path: Path) -> None:
    """The broken bond and a second contact between the two source bodies change by kN away
    from the centre; they enter from both sides and cancel, leaving the four-contact couple."""
    w = 10
    m0 = 2.0 * 250.0 * 1e-4
    cs = four_contacts(1, 1e-4, 250.0, "shear", w)
    for p, ch in (((3e-4, 1e-4), (-4e3, 700.0)), ((2e-4, -1e-4), (1e3, -2e3))):
        cs.append(contact(1, 2, p, ch, w, ref=(900.0, -300.0)))
        cs.append(contact(2, 1, p, (-ch[0], -ch[1]), w, ref=(-900.0, 300.0)))
    # two contact points between bodies 1 and 2: disc 2 is a seed of crystal 7 (body 1000 + 7)
    for c in cs:
        if c.source == 2:
            c.body = 1007
        if c.other == 2:
            c.other_body = 1007
    b = StoreBuilder(window_max=w, timestep=1e-8)
    b.add_crack(0, 0.0, 0.0, 1, 2, cs, mode=2, body_j=1007)
    b.write(tmp_path / "i.zarr")
    e = analyse_run(tmp_path / "i.zarr", STEPS.model_copy(update={"window_steps": w}), workers=0)
    assert float(e.m0[0]) == pytest.approx(m0, rel=1e-12)
    assert float(e.mxy[0]) == pytest.approx(m0, rel=1e-12)
    assert abs(float(e.mxx[0])) < 1e-12 * m0 and abs(float(e.myy[0])) < 1e-12 * m0


def test_clustering_works_on_bodies(tmp_path: Path) -> None:
    """Two cracks on different seeds (5 and 9) of one crystal (body 2000) share no disc but
    share a body: one event under ``shared_disc``; with free discs they would be two."""
    w = 10
    for crystal, n_events in ((True, 1), (False, 2)):
        b = StoreBuilder(window_max=w, timestep=1e-8)
        body = 2000 if crystal else None
        b.add_crack(0, 0.0, 0.0, 5, 7, [contact(5, 7, (0.0, 0.0), (1.0, 0.0), w)], body_i=body)
        b.add_crack(3, 1e-3, 0.0, 9, 11, [contact(9, 11, (1e-3, 0.0), (1.0, 0.0), w)], body_i=body)
        path = tmp_path / f"b{crystal}.zarr"
        b.write(path)
        ev = analyse_run(path, STEPS.model_copy(update={"window_steps": 5}), workers=0)
        assert ev.sizes["event"] == n_events
        assert int(ev.n_bodies.values.sum()) == (3 if crystal else 4)


def test_layout1_store_is_read_with_a_note(tmp_path: Path) -> None:
    b = StoreBuilder(window_max=20, timestep=1e-8, layout=1)
    b.add_crack(1000, 0.0, 0.0, 1, 2, four_contacts(1, 1e-4, 250.0, "shear", 20), mode=2)
    b.write(tmp_path / "old.zarr")
    ev = analyse_run(tmp_path / "old.zarr", STEPS, workers=0)
    assert ev.attrs["layout_note"].startswith("store layout 1:")
    assert float(ev.m0[0]) == pytest.approx(2.0 * 250.0 * 1e-4, rel=1e-12)
    assert np.isnan(float(ev.energy[0])) and "unavailable" in ev.attrs["energy_source"]


def test_store_without_cracks_gives_an_empty_catalog(tmp_path: Path) -> None:
    StoreBuilder(window_max=10).write(tmp_path / "e.zarr")
    ev = analyse_run(tmp_path / "e.zarr", AEConfig(), workers=0)
    assert ev.sizes["event"] == 0 and ev.sizes["member"] == 0
    assert ev.attrs["n_cracks_used"] == 0
