"""Force-chain segments and statistics (Fig 6) on a lattice with known contact forces."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from mcsflow.analysis import force_segments, force_stats
from tests.analysis.synthetic_store import FORCE_CYCLE, lattice


def snapshot() -> xr.Dataset:
    discs, contacts = lattice()
    ds = xr.Dataset({k: ("disc", v) for k, v in discs.items()})
    for k, v in contacts.items():
        ds[k] = ("contact", v)
    ds.attrs.update(point="C", strain=3e-3, stress=4e6, step=10, time=1e-6)
    return ds


def test_segments_known_geometry() -> None:
    ds = snapshot()
    seg = force_segments(ds)
    n_lattice = ds.sizes["contact"] - 2
    assert seg.force.size == n_lattice + 1  # the open (zero-force) contact is left out
    assert seg.point == "C" and seg.strain == 3e-3
    # disc-disc segments join the two centres
    x, y = ds["x"].values, ds["y"].values
    i, j = ds["i"].values[0], ds["j"].values[0]
    np.testing.assert_allclose(seg.start[0], [x[i], y[i]])
    np.testing.assert_allclose(seg.end[0], [x[j], y[j]])
    # the wall contact ends at its contact point on the bottom wall
    np.testing.assert_allclose(seg.end[-1], [x[0], 0.0])
    assert seg.force[-1] == pytest.approx(1000.0)
    np.testing.assert_allclose(seg.force[:n_lattice], FORCE_CYCLE[np.arange(n_lattice) % 4])


def test_stats_known_answers() -> None:
    seg = force_segments(snapshot())
    st = force_stats(seg)
    f = np.r_[FORCE_CYCLE[np.arange(seg.force.size - 1) % 4], 1000.0]
    assert st.n_contacts == f.size
    assert st.mean == pytest.approx(f.mean())
    assert st.max == 3000.0
    assert st.share_band == pytest.approx(((f >= 500) & (f <= 2500)).mean())
    narrow = force_stats(seg, band_low=2500.0, band_high=3500.0)
    assert narrow.share_band == pytest.approx((f == 3000.0).mean())


def test_empty_snapshot_stats_nan() -> None:
    ds = snapshot()
    ds["fx"] = ds["fx"] * 0.0
    ds["fy"] = ds["fy"] * 0.0
    st = force_stats(force_segments(ds))
    assert st.n_contacts == 0 and np.isnan(st.mean)
