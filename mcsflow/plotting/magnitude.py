"""Fig 8: Mw histogram with its Gaussian fit; the Gutenberg-Richter plot."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from mcsflow.analysis import reference
from mcsflow.analysis.magnitude_stats import GutenbergRichter, MwHistogram, cumulative_counts
from mcsflow.plotting._figure import new_figure


def plot_mw_histogram(hist: MwHistogram) -> Figure:
    """Probability density per bin, the fitted Gaussian and the paper's most likely band."""
    fig = new_figure(6.4, 4.4)
    ax = fig.add_subplot()
    if hist.n:
        w = float(hist.edges[1] - hist.edges[0])
        ax.bar(
            hist.centres, hist.density, width=w * 0.95, color="tab:gray", label=f"{hist.n} events"
        )
        if np.isfinite(hist.mu):
            mm = np.linspace(hist.edges[0], hist.edges[-1], 300)
            ax.plot(
                mm,
                hist.gaussian(mm),
                color="tab:red",
                label=f"Gaussian μ = {hist.mu:.2f}, σ = {hist.sigma:.2f}, R² = {hist.r2:.3f}",
            )
    ax.axvspan(
        reference.MW["most_likely_low"],
        reference.MW["most_likely_high"],
        color="tab:blue",
        alpha=0.15,
        label="paper: most likely −6.8 … −6.6",
    )
    ax.set_xlabel("moment magnitude Mw")
    ax.set_ylabel("probability density")
    ax.legend(fontsize=8)
    ax.set_title("Mw distribution (Fig 8)")
    return fig


def plot_gutenberg_richter(mw: np.ndarray, gr: GutenbergRichter) -> Figure:
    """log10 N(>= M) against M with the fitted line above Mc."""
    fig = new_figure(6.0, 4.4)
    ax = fig.add_subplot()
    m, n = cumulative_counts(np.asarray(mw, dtype=np.float64))
    ax.semilogy(m, n, ".", color="k", ms=4, label="N(≥ Mw)")
    if np.isfinite(gr.b):
        mm = np.linspace(gr.mc, float(m.max()), 50)
        ax.semilogy(
            mm,
            10 ** (gr.a - gr.b * mm),
            color="tab:red",
            label=f"b = {gr.b:.2f} ± {gr.b_err:.2f} (ML), Mc = {gr.mc:.2f}",
        )
        ax.axvline(gr.mc, color="tab:red", ls=":", lw=1)
    ax.set_xlabel("moment magnitude Mw")
    ax.set_ylabel("N(≥ Mw)")
    ax.legend(fontsize=8)
    ax.set_title("Gutenberg-Richter")
    return fig
