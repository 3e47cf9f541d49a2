"""Known-answer stores: double couple, opening, window at W_max, de-duplication, clustering."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mcsflow.ae.run import analyse_run
from mcsflow.ae.synthetic import StoreBuilder
from mcsflow.config.ae import AEConfig
from mcsflow.errors import InputFileError

from ._stores import contact, single_crack_store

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
    # 4 ring contacts + the broken bond counted once (both discs are sources)
    assert int(e.n_contacts) == 5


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


def test_window_cut_exactly_at_window_max(tmp_path: Path) -> None:
    """A ramp reaches its maximum at offset W: a window of W steps sees it, W - 1 does not."""
    w = 16
    m0 = single_crack_store(tmp_path / "w.zarr", "shear", w=w, ramp=True)
    e = analyse_run(tmp_path / "w.zarr", STEPS.model_copy(update={"window_steps": w}), workers=0)
    assert int(e.end_step[0]) == 1000 + w
    assert int(e.peak_step[0]) == 1000 + w
    assert float(e.m0[0]) == pytest.approx(m0, rel=1e-12)
    assert float(e.held_fraction[0]) == 0.0
    assert float(e.peak_time[0]) == pytest.approx((1000 + w) * 1e-8, rel=1e-12)
    short = STEPS.model_copy(update={"window_steps": w - 1})
    e = analyse_run(tmp_path / "w.zarr", short, workers=0)
    assert int(e.peak_step[0]) == 1000 + w - 1
    assert float(e.m0[0]) == pytest.approx(m0 * (w - 1) / w, rel=1e-12)
    too_long = STEPS.model_copy(update={"window_steps": w + 1})
    with pytest.raises(InputFileError, match=r"ae\.window_steps: .*window_max = 16"):
        analyse_run(tmp_path / "w.zarr", too_long, workers=0)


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
    """Two cracks of one event track the same contact; it counts once, ΔF from the first ref.

    Crack A (discs 1, 2) at step 0 and x = -b; crack B (discs 2, 3) at step 5 and x = +b, so the
    event centre is the origin.  Contact (2, 20) at (0, a) changes its exerted x-force linearly
    from its value before A: g · (t + 1) / 10 for t = 0..15 (both cracks record it).  Every other
    contact is constant, so only this one contributes: M_xy(t) = g ((t + 1) / 10) a.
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
    builder.add_crack(0, -b_, 0.0, 1, 2, ca)
    builder.add_crack(5, b_, 0.0, 2, 3, cb)
    builder.write(tmp_path / "d.zarr")
    cfg = AEConfig(window="steps", window_steps=w, cluster="shared_disc")
    ev = analyse_run(tmp_path / "d.zarr", cfg, workers=0)
    assert ev.sizes["event"] == 1
    e = ev.isel(event=0)
    assert int(e.n_cracks) == 2 and int(e.start_step) == 0 and int(e.end_step) == 15
    # distinct contacts: (2,20), {1,2}, {2,3}, (1,11), (3,30)
    assert int(e.n_contacts) == 5
    # exerted change of (2, 20) at t = 15 since before A (t = -1) is +1.6 g along x, R = (0, a);
    # with the reference of B (t = 4) it would be 1.1 g, counted twice 2.7 g
    assert int(e.peak_step) == 15
    assert float(e.mxy) == pytest.approx(1.6 * g * a, rel=1e-12)
    assert float(e.m0) == pytest.approx(1.6 * g * a / 2.0, rel=1e-12)  # sym part: ±(M_xy/2)
    assert float(e.antisym_ratio) == pytest.approx(0.5, rel=1e-12)  # |M_xy - 0| / 2 / |M_xy|
    # held: only (1, 11) is recorded by A alone (steps 0..10; {1,2} is also tracked by B through
    # disc 2), so 5 of the 5 contacts x 16 steps are held
    assert float(e.held_fraction) == pytest.approx(5 / (5 * 16), rel=1e-12)
    assert list(ev.member_crack.values) == [0, 1]


def test_store_without_cracks_gives_an_empty_catalog(tmp_path: Path) -> None:
    StoreBuilder(window_max=10).write(tmp_path / "e.zarr")
    ev = analyse_run(tmp_path / "e.zarr", AEConfig(), workers=0)
    assert ev.sizes["event"] == 0 and ev.sizes["member"] == 0
    assert ev.attrs["n_cracks_used"] == 0
