"""Fig 5: axial stress-strain curve with the monitoring points and the crack counts by mode."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from mcsflow.analysis.macro import MacroParameters
from mcsflow.analysis.points import EXTRA_POINTS, MonitoringPoint
from mcsflow.plotting._figure import new_figure


def plot_stress_strain(
    history: xr.Dataset, points: list[MonitoringPoint], macro: MacroParameters
) -> Figure:
    """Stress [MPa] against strain [per mille], points A-E and the peak marked; a second axis
    shows the cumulative tensile and shear crack counts (``history`` group variables)."""
    e = np.asarray(history["strain"].values) * 1e3
    s = np.asarray(history["stress"].values) / 1e6
    fig = new_figure(7.0, 4.8)
    ax = fig.add_subplot()
    ax.plot(e, s, color="k", lw=1.4, label="stress")
    for p in points:
        if p.reached and p.name not in EXTRA_POINTS:
            ax.plot(p.strain * 1e3, p.stress / 1e6, "o", color="tab:blue", ms=6)
            ax.annotate(
                p.name,
                (p.strain * 1e3, p.stress / 1e6),
                xytext=(4, 6),
                textcoords="offset points",
                fontsize=10,
                color="tab:blue",
            )
    ax.plot(
        macro.peak_strain * 1e3,
        macro.peak_stress / 1e6,
        "*",
        color="tab:red",
        ms=11,
        label=f"peak {macro.peak_stress / 1e6:.2f} MPa at {macro.peak_strain * 1e3:.2f} ‰",
    )
    if np.isfinite(macro.modulus_secant):
        ee = np.array([0.0, macro.strain_50 * 1e3])
        ax.plot(
            ee,
            ee * 1e-3 * macro.modulus_secant / 1e6,
            "--",
            color="tab:red",
            lw=1,
            label=f"E (secant, 50 %) {macro.modulus_secant / 1e9:.2f} GPa",
        )
    ax.set_xlabel("axial strain [‰]")
    ax.set_ylabel("axial stress [MPa]")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax2 = ax.twinx()
    ax2.plot(e, history["cracks_tensile"].values, color="tab:orange", lw=1, label="tensile cracks")
    ax2.plot(e, history["cracks_shear"].values, color="tab:green", lw=1, label="shear cracks")
    ax2.set_ylabel("cumulative cracks")
    ax2.set_ylim(bottom=0)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="best", fontsize=8)
    ax.set_title("Stress-strain curve with monitoring points (Fig 5)")
    return fig
