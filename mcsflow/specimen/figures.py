"""Figures of the genesis: PSD target vs generated (paper Fig 3), crystal stages (Fig 2).

matplotlib is imported lazily (Agg backend); each function writes one PNG and returns its path.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from mcsflow.specimen.crystals import CrystalParams, SeedLattice, _inside, draw_polygons


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_psd(size: np.ndarray, target: np.ndarray, radii: np.ndarray, path: str | Path) -> Path:
    """Fig 3: target PSD (sizes [m], percent passing) and the generated curve of ``radii`` [m]."""
    plt = _plt()
    d = np.sort(2.0 * np.asarray(radii))
    cum = 100.0 * np.cumsum(d * d) / np.sum(d * d) if d.size else d
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(d * 1e3, cum, "-", lw=1.5, label=f"generated ({d.size:,} discs)")
    ax.semilogx(np.asarray(size) * 1e3, target, "o--", label="target table")
    ax.set_xlabel("grain size d [mm]")
    ax.set_ylabel("percent passing by mass (area) [%]")
    ax.set_ylim(0, 100)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_crystal_stages(
    params: CrystalParams, seed_radius: float, path: str | Path, seed: int = 0
) -> Path:
    """Fig 2: (a) initial body, (b) characteristic circles, (c) vertices, (d) polygon + seeds."""
    plt = _plt()
    rng = np.random.default_rng(seed)
    box = 3.0 * params.r_max * (1.0 + params.gamma)
    pol = draw_polygons(1, params, box, box, rng)
    # centre the polygon in the box for the picture
    shift_x, shift_y = box / 2 - pol.xc[0], box / 2 - pol.yc[0]
    xc, yc = box / 2, box / 2
    n = int(pol.count[0])
    vx, vy = pol.vx[0, :n] + shift_x, pol.vy[0, :n] + shift_y
    lat = SeedLattice.for_box(seed_radius, box, box)
    sx, sy = lat.xy(np.arange(lat.size))
    inside = np.array([_inside(a, b, vx, vy, n) for a, b in zip(sx, sy, strict=True)])
    t = np.linspace(0, 2 * math.pi, 200)
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.8))
    titles = ["(a) initial body R", "(b) R_in, R_out", "(c) vertices", "(d) polygon and seeds"]
    for k, ax in enumerate(axes):
        ax.set_aspect("equal")
        ax.set_xlim(xc - 1.6 * pol.outer[0], xc + 1.6 * pol.outer[0])
        ax.set_ylim(yc - 1.6 * pol.outer[0], yc + 1.6 * pol.outer[0])
        ax.set_title(titles[k], fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
        if k <= 2:
            ax.plot(xc + pol.body_radius[0] * np.cos(t), yc + pol.body_radius[0] * np.sin(t), "k-")
            ax.plot(xc, yc, "k+")
        if 1 <= k <= 2:
            for rr, style in ((pol.inner[0], "b--"), (pol.outer[0], "r--")):
                ax.plot(xc + rr * np.cos(t), yc + rr * np.sin(t), style, lw=1)
        if k == 2:
            ax.plot(vx, vy, "go")
            for a, b in zip(vx, vy, strict=True):
                ax.plot([xc, a], [yc, b], "g:", lw=0.8)
        if k == 3:
            from matplotlib.collections import EllipseCollection

            for sel, colour in ((~inside, "0.85"), (inside, "tab:orange")):
                ax.add_collection(
                    EllipseCollection(
                        2 * seed_radius, 2 * seed_radius, 0.0, units="x",
                        offsets=np.column_stack([sx[sel], sy[sel]]),
                        offset_transform=ax.transData, facecolors=colour, edgecolors="none",
                    )
                )  # fmt: skip
            ax.fill(vx, vy, fill=False, edgecolor="k", lw=1.5)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
