"""Every figure plots the analysis numbers it is given (line data, bar heights, image, axes
limits), renders to PNG, and never touches pyplot."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from mcsflow.analysis import (
    b_value,
    cloud_maps,
    fit_growth,
    force_segments,
    macro_parameters,
    mw_histogram,
)
from mcsflow.analysis.magnitude_stats import cumulative_counts
from mcsflow.analysis.points import MonitoringPoint
from mcsflow.plotting import (
    plot_cloud_map,
    plot_crack_growth,
    plot_force_chains,
    plot_gutenberg_richter,
    plot_mw_histogram,
    plot_stress_strain,
    save,
)
from tests.analysis.synthetic_store import history_rows, lattice

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def no_pyplot_figures() -> Iterator[None]:
    """pyplot is imported here on purpose: a figure made through it would be registered."""
    assert plt.get_fignums() == []
    yield
    assert plt.get_fignums() == [], "a plotting function went through pyplot"


@pytest.fixture
def history() -> xr.Dataset:
    return xr.Dataset({k: ("sample", v) for k, v in history_rows().items()})


def points() -> list[MonitoringPoint]:
    return [
        MonitoringPoint("A", 1e-3, 2000, 1e-3, 2.4e6, True),
        MonitoringPoint("B", 2e-3, 4000, 2e-3, 4.0e6, True),
        MonitoringPoint("F", 9e-3, -1, np.nan, np.nan, False),
    ]


def _line(ax, label: str):  # type: ignore[no-untyped-def]
    (line,) = [ln for ln in ax.get_lines() if ln.get_label().startswith(label)]
    return line


def test_stress_strain_plots_the_history(history: xr.Dataset, tmp_path: Path) -> None:
    """The curve is (strain ‰, stress MPa) of the history; the reached points A, B are marked
    (not the unreached F); the peak star and the secant line come from the macro parameters;
    both axes start at 0; the twin axis carries the crack counts."""
    m = macro_parameters(history["strain"].values, history["stress"].values)
    fig = plot_stress_strain(history, points(), m)
    ax, ax2 = fig.axes[0], fig.axes[1]
    curve = _line(ax, "stress")
    np.testing.assert_array_equal(curve.get_xdata(), history["strain"].values * 1e3)
    np.testing.assert_array_equal(curve.get_ydata(), history["stress"].values / 1e6)
    marks = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    xy = np.array(sorted((float(ln.get_xdata()[0]), float(ln.get_ydata()[0])) for ln in marks))
    np.testing.assert_allclose(xy, [[1.0, 2.4], [2.0, 4.0]], rtol=1e-12)
    assert [t.get_text() for t in ax.texts] == ["A", "B"]
    star = _line(ax, "peak")
    assert star.get_xdata()[0] == pytest.approx(m.peak_strain * 1e3)
    assert star.get_ydata()[0] == pytest.approx(m.peak_stress / 1e6)
    sec = _line(ax, "E (secant")
    x, y = sec.get_xdata(), sec.get_ydata()
    assert x[-1] == pytest.approx(m.strain_50 * 1e3)
    assert (y[-1] - y[0]) / (x[-1] - x[0]) == pytest.approx(m.modulus_secant / 1e9)  # MPa/‰
    assert ax.get_xlim()[0] == 0.0 and ax.get_ylim()[0] == 0.0
    assert ax.get_ylim()[1] >= m.peak_stress / 1e6
    tens = _line(ax2, "tensile")
    np.testing.assert_array_equal(tens.get_ydata(), history["cracks_tensile"].values)
    data = save(fig, tmp_path / "ss.png").read_bytes()
    assert data[:8] == PNG


def test_crack_growth_plots_counts_and_fit(history: xr.Dataset) -> None:
    step = history["step"].values
    total = (history["cracks_tensile"] + history["cracks_shear"]).values
    fit = fit_growth(step, total)
    assert fit.ok
    ax = plot_crack_growth(step, total, fit).axes[0]
    run = _line(ax, "run")
    np.testing.assert_array_equal(run.get_xdata(), step)
    np.testing.assert_array_equal(run.get_ydata(), total)
    f = _line(ax, "fit")
    np.testing.assert_allclose(f.get_ydata(), fit.predict(f.get_xdata()), rtol=1e-12)
    assert ax.get_ylim() == pytest.approx((-0.05 * 1.15 * total.max(), 1.15 * total.max()))
    bad = fit_growth(step[:3], total[:3])
    ax_bad = plot_crack_growth(step[:3], total[:3], bad).axes[0]
    assert not [ln for ln in ax_bad.get_lines() if ln.get_label().startswith("fit")]
    assert ax_bad.texts[0].get_text().startswith("no fit:")


def test_magnitude_figures_plot_the_statistics(rng: np.random.Generator) -> None:
    mw = rng.normal(-6.7, 0.25, 500)
    hist = mw_histogram(mw)
    ax = plot_mw_histogram(hist).axes[0]
    bars = ax.patches[: hist.centres.size]
    heights = np.array([b.get_height() for b in bars])
    centres = np.array([b.get_x() + 0.5 * b.get_width() for b in bars])
    np.testing.assert_allclose(heights, hist.density, rtol=1e-12)
    np.testing.assert_allclose(centres, hist.centres, rtol=1e-12)
    g = _line(ax, "Gaussian")
    np.testing.assert_allclose(g.get_ydata(), hist.gaussian(g.get_xdata()), rtol=1e-12)
    gr = b_value(mw)
    ax = plot_gutenberg_richter(mw, gr).axes[0]
    m, n = cumulative_counts(mw)
    pts = _line(ax, "N(")
    np.testing.assert_array_equal(pts.get_xdata(), m)
    np.testing.assert_array_equal(pts.get_ydata(), n)
    fit = _line(ax, "b =")
    xx = fit.get_xdata()
    np.testing.assert_allclose(fit.get_ydata(), 10 ** (gr.a - gr.b * xx), rtol=1e-12)
    assert xx[0] == pytest.approx(gr.mc) and ax.get_yscale() == "log"


def test_cloud_map_and_force_chains_plot_their_arrays(rng: np.random.Generator) -> None:
    n = 60
    ev = xr.Dataset(
        {
            "start_step": ("event", np.sort(rng.integers(0, 5000, n))),
            "x": ("event", rng.uniform(0, 0.005, n)),
            "y": ("event", rng.uniform(0, 0.01, n)),
            "mw": ("event", rng.normal(-6.7, 0.25, n)),
        }
    )
    maps = cloud_maps(ev, points(), (0.0, 0.005, 0.0, 0.01), nx=20)
    fig = plot_cloud_map(maps, "B", events=ev)
    ax = fig.axes[0]
    (im,) = ax.get_images()
    k = maps.attrs["points"].split().index("B")
    np.testing.assert_array_equal(np.ma.filled(im.get_array(), np.nan), maps["mw_map"].values[k])
    finite = maps["mw_map"].values[np.isfinite(maps["mw_map"].values)]
    assert im.get_clim() == (float(finite.min()), float(finite.max()))
    gx, gy = maps["grid_x"].values * 1e3, maps["grid_y"].values * 1e3
    x0, x1, y0, y1 = im.get_extent()
    assert (x0 + x1) / 2 == pytest.approx((gx[0] + gx[-1]) / 2)
    assert (y0 + y1) / 2 == pytest.approx((gy[0] + gy[-1]) / 2)
    dots = ax.get_lines()[0]
    np.testing.assert_allclose(dots.get_xdata(), ev["x"].values * 1e3)
    discs, contacts = lattice()
    ds = xr.Dataset({k: ("disc", v) for k, v in discs.items()})
    for key, v in contacts.items():
        ds[key] = ("contact", v)
    ds.attrs.update(point="B", strain=2e-3, stress=4e6)
    seg = force_segments(ds)
    fig = plot_force_chains(seg, fmax=4000.0, cracks_xy=np.array([[0.001, 0.002]]))
    ax = fig.axes[0]
    (lc,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(lc.get_segments()) == seg.force.size
    widths = np.sort(np.asarray(lc.get_linewidths()))
    np.testing.assert_allclose(widths, np.sort(0.1 + 2.5 * seg.force / 4000.0), rtol=1e-12)
    np.testing.assert_allclose(np.sort(lc.get_array()), np.sort(seg.force / 1e3), rtol=1e-12)
    pts = np.concatenate([seg.start, seg.end]) * 1e3
    assert ax.get_xlim() == pytest.approx((pts[:, 0].min(), pts[:, 0].max()))
    assert ax.get_ylim() == pytest.approx((pts[:, 1].min(), pts[:, 1].max()))
    crack = _line(ax, "1 cracks")
    assert (crack.get_xdata()[0], crack.get_ydata()[0]) == pytest.approx((1.0, 2.0))
    assert isinstance(fig, Figure)
