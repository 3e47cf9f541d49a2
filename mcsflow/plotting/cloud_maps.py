"""Fig 7: Mw cloud map at one monitoring point."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from mcsflow.plotting._figure import new_figure


def plot_cloud_map(
    maps: xr.Dataset,
    point: str,
    *,
    events: xr.Dataset | None = None,
    clim: tuple[float, float] | None = None,
) -> Figure:
    """The ``mw_map`` of ``point`` (from :func:`mcsflow.analysis.cloud_maps.cloud_maps`) in mm,
    yellow (small Mw) to dark red (large); event centres used for it as dots if given."""
    names = maps.attrs["points"].split()
    k = names.index(point)
    grid = maps["mw_map"].values[k]
    gx = maps["grid_x"].values * 1e3
    gy = maps["grid_y"].values * 1e3
    width = float(gx[-1] - gx[0]) if gx.size > 1 else 1.0
    height = float(gy[-1] - gy[0]) if gy.size > 1 else 1.0
    fig = new_figure(3.6, max(3.0, 3.0 * height / width + 0.6))
    ax = fig.add_subplot()
    if clim is None:
        finite = maps["mw_map"].values[np.isfinite(maps["mw_map"].values)]
        clim = (float(finite.min()), float(finite.max())) if finite.size else (-7.6, -6.1)
        if clim[1] <= clim[0]:
            clim = (clim[0] - 0.1, clim[1] + 0.1)
    dx = (gx[1] - gx[0]) / 2 if gx.size > 1 else 0.5
    dy = (gy[1] - gy[0]) / 2 if gy.size > 1 else 0.5
    im = ax.imshow(
        grid,
        origin="lower",
        cmap="YlOrRd",
        vmin=clim[0],
        vmax=clim[1],
        interpolation="nearest",
        extent=(gx[0] - dx, gx[-1] + dx, gy[0] - dy, gy[-1] + dy),
    )
    n_ev = int(maps["map_events"].values[k])
    if events is not None and n_ev:
        ax.plot(
            events["x"].values * 1e3, events["y"].values * 1e3, ".", ms=1.5, color="k", alpha=0.4
        )
    fig.colorbar(im, ax=ax, label="Mw", shrink=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    method = maps.attrs["map_method"].split(",")[k]
    ax.set_title(f"Mw cloud map at {point}\n{n_ev} events, {method}", fontsize=9)
    return fig
