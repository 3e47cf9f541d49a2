"""Sand particle size distribution (paper Fig 3): read a PSD table, sample disc radii from it.

A PSD table gives grain size d (sieve size = disc diameter) against percent passing by mass. In 2-D
(unit thickness) mass is proportional to disc area, so "percent passing at d" is the share of the
total sand area held by discs of diameter <= d.

Sampling (``sample_radii``): between two table rows the mass is taken as uniform in d (linear
interpolation of the curve). For a bin [d0, d1] holding the area fraction ΔF of the sand area A,
diameters are drawn from the number density ∝ d^-2 (uniform mass in d), whose inverse CDF is
d = 1 / (1/d0 - u (1/d0 - 1/d1)) and whose mean disc area is π d0 d1 / 4. Discs are drawn until the
bin holds ΔF·A (the last disc is kept if that brings the bin closer to its target), so the
generated curve matches the table at every row up to one disc's area per bin.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt

from mcsflow.errors import InputFileError

FloatArray = npt.NDArray[np.float64]

#: largest grain diameter allowed, as a fraction of the smaller box side
MAX_SIZE_FRACTION_OF_BOX = 0.2
#: most sand discs one specimen may hold (guards against a PSD far too fine for the box)
MAX_DISCS = 5_000_000


@dataclass(frozen=True, slots=True)
class PSD:
    """A particle size distribution table.

    ``size`` grain diameters [m], shape (n,), strictly increasing; ``passing`` percent passing by
    mass [%], shape (n,), non-decreasing from 0 to 100; ``source`` file name or "default".
    """

    size: FloatArray
    passing: FloatArray
    source: str

    def mean_disc_area(self) -> float:
        """Expected area of one disc [m^2] under the sampling rule (number-weighted mean)."""
        d0, d1 = self.size[:-1], self.size[1:]
        frac = np.diff(self.passing) / 100.0
        per_area = np.sum(frac / (np.pi / 4.0 * d0 * d1))
        return float(1.0 / per_area)


def _parse(text: str, src: str) -> PSD:
    rows = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        raise InputFileError(f"{src}: empty PSD table")
    reader = csv.reader(rows)
    header = [h.strip().lower() for h in next(reader)]
    if header[:2] != ["size_mm", "percent_passing"]:
        raise InputFileError(
            f"{src}: PSD header must be 'size_mm,percent_passing' (got {','.join(header)!r})"
        )
    sizes: list[float] = []
    passing: list[float] = []
    for lineno, row in enumerate(reader, start=2):
        if len(row) < 2:
            raise InputFileError(f"{src}: PSD row {lineno}: needs two columns")
        try:
            sizes.append(float(row[0]))
            passing.append(float(row[1]))
        except ValueError:
            raise InputFileError(f"{src}: PSD row {lineno}: values must be numbers") from None
    s = np.asarray(sizes, dtype=np.float64)
    p = np.asarray(passing, dtype=np.float64)
    validate_table(s, p, src)
    return PSD(size=s * 1.0e-3, passing=p, source=src)


def validate_table(size_mm: FloatArray, passing: FloatArray, src: str) -> None:
    """Check a PSD table; raise :class:`InputFileError` with a one-line reason."""
    if size_mm.size < 2:
        raise InputFileError(f"{src}: PSD needs at least two rows")
    if not np.all(np.isfinite(size_mm)) or not np.all(np.isfinite(passing)):
        raise InputFileError(f"{src}: PSD values must be finite")
    if np.any(size_mm <= 0):
        raise InputFileError(f"{src}: PSD sizes must be positive")
    if np.any(np.diff(size_mm) <= 0):
        raise InputFileError(f"{src}: PSD sizes must be strictly increasing (table unsorted)")
    if np.any(passing < 0) or np.any(passing > 100):
        raise InputFileError(f"{src}: PSD percent_passing must lie in 0-100")
    if np.any(np.diff(passing) < 0):
        raise InputFileError(f"{src}: PSD percent_passing must not decrease with size")
    if passing[0] != 0 or passing[-1] != 100:
        raise InputFileError(
            f"{src}: PSD percent_passing must start at 0 and end at 100 (bounded size range)"
        )


def load_psd(path: str | Path | None = None) -> PSD:
    """Read a PSD CSV (``size_mm,percent_passing``; ``#`` comments); None/'default' = shipped."""
    if path is None or str(path) == "default":
        text = resources.files("mcsflow.data").joinpath("psd_default.csv").read_text("utf-8")
        return _parse(text, "default")
    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"sand.psd: no such PSD file: {p}")
    try:
        text = p.read_text("utf-8")
    except UnicodeDecodeError:
        raise InputFileError(f"{p}: PSD file is not text") from None
    return _parse(text, str(p))


def check_box(psd: PSD, width: float, height: float, sand_area: float) -> None:
    """Refuse a PSD that is incompatible with the box (sizes and counts in m, m^2)."""
    side = min(width, height)
    if psd.size[-1] > MAX_SIZE_FRACTION_OF_BOX * side:
        raise InputFileError(
            f"{psd.source}: largest PSD size {psd.size[-1] * 1e3:.3g} mm exceeds "
            f"{MAX_SIZE_FRACTION_OF_BOX:g} x the box side {side * 1e3:.3g} mm: the box is too "
            f"small for this PSD (a side of at least "
            f"{psd.size[-1] / MAX_SIZE_FRACTION_OF_BOX * 1e3:.3g} mm is needed: raise "
            "geometry.scale)"
        )
    expected = sand_area / psd.mean_disc_area()
    if expected > MAX_DISCS:
        raise InputFileError(
            f"{psd.source}: PSD too fine for the box: about {expected:.3g} sand discs "
            f"(limit {MAX_DISCS:,})"
        )


def sample_radii(psd: PSD, sand_area: float, rng: np.random.Generator) -> FloatArray:
    """Disc radii [m], shape (n,), whose total area π Σ r² ≈ ``sand_area`` [m^2] follows ``psd``.

    Bins are filled from the table (see module docstring); the result is sorted by decreasing
    radius (the order placement wants).
    """
    out: list[FloatArray] = []
    for k in range(psd.size.size - 1):
        d0, d1 = float(psd.size[k]), float(psd.size[k + 1])
        target = sand_area * (psd.passing[k + 1] - psd.passing[k]) / 100.0
        if target <= 0.0:
            continue
        mean_a = np.pi / 4.0 * d0 * d1
        got: list[FloatArray] = []
        total = 0.0
        while True:
            n_draw = int((target - total) / mean_a * 1.1) + 16
            u = rng.random(n_draw)
            d = 1.0 / (1.0 / d0 - u * (1.0 / d0 - 1.0 / d1))
            a = np.pi / 4.0 * d * d
            cum = total + np.cumsum(a)
            idx = int(np.searchsorted(cum, target))
            if idx < n_draw:
                # keep disc idx if it brings the bin closer to its target
                before = total if idx == 0 else cum[idx - 1]
                keep = idx + 1 if (cum[idx] - target) < (target - before) else idx
                got.append(d[:keep])
                break
            got.append(d)
            total = float(cum[-1])
        out.append(np.concatenate(got))
    diam = np.concatenate(out) if out else np.zeros(0)
    return np.sort(diam)[::-1] * 0.5


def passing_curve(psd: PSD, radii: FloatArray) -> FloatArray:
    """Generated percent passing by area [%] at the table sizes, shape like ``psd.size``."""
    d = np.sort(2.0 * np.asarray(radii, dtype=np.float64))
    a = np.cumsum(np.pi / 4.0 * d * d)
    if a.size == 0:
        return np.zeros_like(psd.size)
    # discs with d <= size (tiny tolerance: the table edges themselves count as passing)
    idx = np.searchsorted(d, psd.size * (1.0 + 1e-12), side="right")
    passed = np.where(idx > 0, a[np.maximum(idx - 1, 0)], 0.0)
    return 100.0 * passed / a[-1]


def max_deviation(psd: PSD, radii: FloatArray) -> float:
    """Largest |generated − target| percent passing over the table rows [%]."""
    return float(np.max(np.abs(passing_curve(psd, radii) - psd.passing)))
