"""The stress-strain band of an ensemble (matplotlib, non-interactive backend)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import xarray as xr


def member_colors(ds: xr.Dataset) -> list[str] | None:
    """One matplotlib colour per member when the ensemble has several loading paths of a seed:
    the paths of one specimen share their colour (``C0`` … ``C9``, repeating after ten seeds),
    so the eye can tell the path spread from the specimens' spread. ``None`` without paths."""
    if "path" not in ds or len(np.unique(ds["path"].values)) < 2:
        return None
    seeds = ds["seed"].values
    order = {int(s): k for k, s in enumerate(dict.fromkeys(int(v) for v in seeds))}
    return [f"C{order[int(s)] % 10}" for s in seeds]


def band_figure(ds: xr.Dataset, path: Path, targets: dict[str, float] | None = None) -> Path:
    """Members' curves, their mean and mean ± std band, the peaks; optional target marker.

    ``ds`` is an ensemble dataset (:func:`mcsflow.calibrate.ensemble.ensemble_dataset`);
    ``targets`` may hold ``peak_stress`` [Pa] and ``peak_strain`` [1] to mark the lab's peak.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = ds["status"].values == 0  # flag 0: ok
    strain = ds["strain"].values * 1e3
    curves = ds["stress_curve"].values[ok] / 1e6
    by_seed = member_colors(ds)
    colors = [c for c, good in zip(by_seed, ok, strict=True) if good] if by_seed else None
    fig, ax = plt.subplots(figsize=(6.0, 4.2), dpi=120)
    for k, row in enumerate(curves):
        ax.plot(strain, row, color=colors[k] if colors else "0.6", lw=0.8, alpha=0.7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns past the shortest run
        n = np.sum(np.isfinite(curves), axis=0)
        mean = np.nanmean(curves, axis=0)
        std = np.nanstd(curves, axis=0, ddof=1) if curves.shape[0] > 1 else np.zeros_like(mean)
    full = n == curves.shape[0]
    tone = "k" if colors else "C0"  # the specimens take C0 … C9
    ax.plot(strain[full], mean[full], color=tone, lw=1.8, label=f"mean of {curves.shape[0]}")
    if curves.shape[0] > 1:
        ax.fill_between(
            strain[full],
            (mean - std)[full],
            (mean + std)[full],
            color="0.5" if colors else "C0",
            alpha=0.25,
            label="mean ± std",
        )
    ax.scatter(
        ds["peak_strain"].values[ok] * 1e3,
        ds["peak_stress"].values[ok] / 1e6,
        s=16,
        c=colors if colors else "C1",
        edgecolors="k",
        linewidths=0.4,
        zorder=3,
        label="member peaks (colour: specimen)" if colors else "member peaks",
    )
    if targets and "peak_stress" in targets and "peak_strain" in targets:
        ax.plot(
            targets["peak_strain"] * 1e3,
            targets["peak_stress"] / 1e6,
            "*",
            ms=12,
            color="C3",
            label="target peak",
        )
    ax.set_xlabel("axial strain [‰]")
    ax.set_ylabel("axial stress [MPa]")
    title = f"{int(ok.sum())} members, scale {float(ds.attrs.get('scale', np.nan)):g}"
    if colors:
        title += f" ({len(np.unique(ds['seed'].values))} specimens, their loading paths)"
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
