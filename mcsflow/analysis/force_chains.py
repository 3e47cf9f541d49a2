"""Force chains (Fig 6): contact-force segments and statistics from ``snapshots/<point>``.

A disc-disc contact (j >= 0) is drawn as the segment between the two disc centres; a
disc-wall contact (j = -1 - wall) as the segment from the disc centre to the contact point.
|F| = hypot(fx, fy) [N per metre thickness] of the total contact force (linear + bond).
Contacts that carry no force (|F| = 0: open, or a broken bond's empty row) are left out of the
segments and of the statistics.

Statistics per point: number of loaded contacts, mean and max |F|, and the share of loaded
contacts with |F| in [``band_low``, ``band_high``] (the paper's 0.5-2.5 kN of the unstable
stage), plus the share of bonded contacts.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from mcsflow.analysis import reference


@dataclass(frozen=True, slots=True)
class ForceSegments:
    """Segments of one snapshot: start and end points [m] (n, 2) and |F| [N] (n,)."""

    point: str
    start: np.ndarray
    end: np.ndarray
    force: np.ndarray
    bonded: np.ndarray
    strain: float
    stress: float


@dataclass(frozen=True, slots=True)
class ForceStats:
    """Contact-force statistics of one snapshot (N per metre thickness)."""

    point: str
    n_contacts: int
    mean: float
    max: float
    p95: float
    share_band: float
    share_bonded: float
    band_low: float
    band_high: float

    def as_dict(self) -> dict[str, float | int | str]:
        """JSON-ready dict."""
        return asdict(self)


def force_segments(snapshot: xr.Dataset, point: str = "") -> ForceSegments:
    """Segments and |F| of the loaded contacts of one snapshot (see the module docstring)."""
    x = np.asarray(snapshot["x"].values, dtype=np.float64)
    y = np.asarray(snapshot["y"].values, dtype=np.float64)
    i = np.asarray(snapshot["i"].values, dtype=np.int64)
    j = np.asarray(snapshot["j"].values, dtype=np.int64)
    f = np.hypot(
        np.asarray(snapshot["fx"].values, dtype=np.float64),
        np.asarray(snapshot["fy"].values, dtype=np.float64),
    )
    cx = np.asarray(snapshot["cx"].values, dtype=np.float64)
    cy = np.asarray(snapshot["cy"].values, dtype=np.float64)
    bonded = np.asarray(snapshot["bonded"].values).astype(bool)
    keep = (f > 0) & (i >= 0) & (i < x.size) & (j < x.size)
    i, j, f, cx, cy, bonded = i[keep], j[keep], f[keep], cx[keep], cy[keep], bonded[keep]
    start = np.column_stack([x[i], y[i]])
    wall = j < 0
    jj = np.where(wall, 0, j)
    end = np.column_stack([np.where(wall, cx, x[jj]), np.where(wall, cy, y[jj])])
    return ForceSegments(
        point=point or str(snapshot.attrs.get("point", "")),
        start=start,
        end=end,
        force=f,
        bonded=bonded,
        strain=float(snapshot.attrs.get("strain", math.nan)),
        stress=float(snapshot.attrs.get("stress", math.nan)),
    )


def force_stats(
    seg: ForceSegments,
    *,
    band_low: float = reference.FORCES["band_low"],
    band_high: float = reference.FORCES["band_high"],
) -> ForceStats:
    """Statistics of |F| over the loaded contacts of one snapshot."""
    f = seg.force
    n = int(f.size)
    if n == 0:
        nan = math.nan
        return ForceStats(seg.point, 0, nan, nan, nan, nan, nan, band_low, band_high)
    in_band = (f >= band_low) & (f <= band_high)
    return ForceStats(
        point=seg.point,
        n_contacts=n,
        mean=float(f.mean()),
        max=float(f.max()),
        p95=float(np.percentile(f, 95)),
        share_band=float(in_band.mean()),
        share_bonded=float(seg.bonded.mean()),
        band_low=band_low,
        band_high=band_high,
    )
