"""Eq 22: cumulative cracks against step with the fitted y = a + B exp(x / d)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from mcsflow.analysis import reference
from mcsflow.analysis.crack_growth import GrowthFit
from mcsflow.plotting._figure import new_figure


def plot_crack_growth(step: np.ndarray, cracks: np.ndarray, fit: GrowthFit) -> Figure:
    """Data (points) and the fit (line, if identifiable); the paper's law as a dotted line."""
    fig = new_figure(6.4, 4.4)
    ax = fig.add_subplot()
    ax.plot(step, cracks, ".", ms=3, color="k", label="run")
    if fit.ok:
        xx = np.linspace(float(np.min(step)), float(np.max(step)), 300)
        ax.plot(
            xx,
            fit.predict(xx),
            color="tab:red",
            label=f"fit: {fit.a:.3g} + {fit.B:.3g} exp(x/{fit.d:.4g}), R² = {fit.r2:.3f}",
        )
    else:
        ax.text(0.03, 0.9, f"no fit: {fit.status}", transform=ax.transAxes, fontsize=8)
    p = reference.EQ22
    xx = np.linspace(float(np.min(step)), float(np.max(step)), 300)
    paper = p["a"] + reference.EQ22_B * np.exp(xx / p["d"])
    ax.plot(xx, paper, ":", color="tab:blue", label="paper eq 22 (R² = 0.992)")
    top = max(float(np.max(cracks)) * 1.15, 1.0)
    ax.set_ylim(-0.05 * top, top)
    ax.set_xlabel("time step")
    ax.set_ylabel("cumulative cracks")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Crack growth (eq 22)")
    return fig
