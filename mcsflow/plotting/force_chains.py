"""Fig 6: force-chain map of one snapshot (segments between disc centres, width ∝ |F|)."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from mcsflow.analysis.force_chains import ForceSegments
from mcsflow.plotting._figure import new_figure

MAX_WIDTH = 2.5  # points, for the largest force on the map


def plot_force_chains(
    seg: ForceSegments,
    *,
    fmax: float | None = None,
    cracks_xy: np.ndarray | None = None,
) -> Figure:
    """Contact forces of one snapshot: line width ∝ |F| / ``fmax``, colour by |F| [kN].

    ``fmax`` (N) fixes the scale across points (default: this snapshot's largest force);
    ``cracks_xy`` (n, 2) [m] marks the cracks formed so far.
    """
    pts = np.concatenate([seg.start, seg.end]) if seg.force.size else np.zeros((1, 2))
    x0, y0 = pts.min(axis=0) * 1e3
    x1, y1 = pts.max(axis=0) * 1e3
    w, h = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
    fig = new_figure(4.0, max(3.0, 3.4 * h / w + 0.6))
    ax = fig.add_subplot()
    top = float(fmax) if fmax else float(seg.force.max()) if seg.force.size else 1.0
    if seg.force.size:
        order = np.argsort(seg.force)  # strong chains drawn last (on top)
        lines = np.stack([seg.start[order], seg.end[order]], axis=1) * 1e3
        f = seg.force[order]
        lc = LineCollection(
            lines,
            linewidths=0.1 + MAX_WIDTH * f / top,
            cmap="viridis",
            norm=Normalize(0.0, top / 1e3),
            capstyle="round",
        )
        lc.set_array(f / 1e3)
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label="|F| [kN per m]", shrink=0.8)
    if cracks_xy is not None and len(cracks_xy):
        ax.plot(
            cracks_xy[:, 0] * 1e3,
            cracks_xy[:, 1] * 1e3,
            ".",
            ms=1.5,
            color="tab:red",
            label=f"{len(cracks_xy)} cracks",
        )
        ax.legend(fontsize=7, loc="upper right")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"Force chains at {seg.point} (ε = {seg.strain * 1e3:.2f} ‰)", fontsize=9)
    return fig
