"""Table 3 of the paper: peak stress, peak strain and elastic modulus from ``history``.

Definitions (stated in every report):

- ``peak_stress`` sigma_p [Pa]: the largest sampled axial stress (compression positive); no
  smoothing, so it is the peak of the curve as sampled every ``output.history_every`` steps.
- ``peak_strain`` eps_p [1]: the axial strain of that sample.
- ``modulus_secant`` [Pa] (the headline E): secant from the origin to the point of the
  pre-peak branch where the stress first reaches 50 % of sigma_p, found by linear
  interpolation between samples: E_sec = 0.5 sigma_p / eps_50.
- ``modulus_tangent`` [Pa]: slope of a least-squares line through the pre-peak samples with
  stress in [40 %, 60 %] of sigma_p (the tangent at 50 %); NaN with fewer than 2 samples there.
- ``modulus_peak_secant`` [Pa]: sigma_p / eps_p (the paper's Table 3 satisfies
  sigma_p / E = eps_p, so this is the closest like-for-like number).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from mcsflow.analysis import reference
from mcsflow.errors import InputFileError

TANGENT_BAND = (0.4, 0.6)


@dataclass(frozen=True, slots=True)
class MacroParameters:
    """Table 3 parameters of one run (SI units)."""

    peak_stress: float
    peak_strain: float
    peak_step: int
    strain_50: float
    modulus_secant: float
    modulus_tangent: float
    modulus_peak_secant: float
    n_samples: int

    def as_dict(self) -> dict[str, float | int]:
        """Plain dict (JSON-ready)."""
        return asdict(self)

    def comparison(self) -> dict[str, dict[str, float]]:
        """This run beside the paper's numerical and physical values (Table 3)."""
        ours = {
            "peak_stress": self.peak_stress,
            "modulus": self.modulus_secant,
            "peak_strain": self.peak_strain,
        }
        return {k: {"run": ours[k], **reference.TABLE3[k]} for k in reference.TABLE3}


def _first_crossing(strain: np.ndarray, stress: np.ndarray, level: float) -> float:
    """Strain where ``stress`` first reaches ``level`` (linear interpolation), NaN if never."""
    above = np.nonzero(stress >= level)[0]
    if above.size == 0:
        return math.nan
    k = int(above[0])
    if k == 0:
        return float(strain[0]) if stress[0] == level or level <= 0 else math.nan
    s0, s1 = stress[k - 1], stress[k]
    e0, e1 = strain[k - 1], strain[k]
    if s1 == s0:
        return float(e1)
    return float(e0 + (level - s0) * (e1 - e0) / (s1 - s0))


def macro_parameters(
    strain: np.ndarray, stress: np.ndarray, step: np.ndarray | None = None
) -> MacroParameters:
    """Table 3 parameters from an axial strain-stress record (see the module docstring).

    Parameters
    ----------
    strain:
        Axial strain per sample [1], shape (n,), in loading order.
    stress:
        Axial stress per sample [Pa], compression positive, shape (n,).
    step:
        Step of each sample (optional, for ``peak_step``; -1 if not given).

    Raises
    ------
    InputFileError
        Fewer than 2 samples, lengths differ, or no positive stress (nothing to measure).
    """
    e = np.asarray(strain, dtype=np.float64)
    s = np.asarray(stress, dtype=np.float64)
    if e.shape != s.shape or e.ndim != 1:
        raise InputFileError(f"history: strain {e.shape} and stress {s.shape} differ")
    ok = np.isfinite(e) & np.isfinite(s)
    idx = np.nonzero(ok)[0]
    if idx.size < 2:
        raise InputFileError(f"history: {idx.size} finite samples; need at least 2")
    e, s = e[idx], s[idx]
    k = int(np.argmax(s))
    sp = float(s[k])
    if sp <= 0.0:
        raise InputFileError("history: stress never positive (no loading recorded)")
    ep = float(e[k])
    pre_e, pre_s = e[: k + 1], s[: k + 1]
    e50 = _first_crossing(pre_e, pre_s, 0.5 * sp)
    e_sec = 0.5 * sp / e50 if e50 > 0 else math.nan
    lo, hi = TANGENT_BAND
    band = (pre_s >= lo * sp) & (pre_s <= hi * sp)
    if int(band.sum()) >= 2 and np.ptp(pre_e[band]) > 0:
        e_tan = float(np.polyfit(pre_e[band], pre_s[band], 1)[0])
    else:
        e_tan = math.nan
    peak_step = -1 if step is None else int(np.asarray(step)[idx][k])
    return MacroParameters(
        peak_stress=sp,
        peak_strain=ep,
        peak_step=peak_step,
        strain_50=e50,
        modulus_secant=e_sec,
        modulus_tangent=e_tan,
        modulus_peak_secant=sp / ep if ep > 0 else math.nan,
        n_samples=int(idx.size),
    )


def table3(history: xr.Dataset) -> MacroParameters:
    """Table 3 parameters of a run's ``history`` group (see :func:`macro_parameters`)."""
    for name in ("strain", "stress", "step"):
        if name not in history:
            raise InputFileError(f"history: variable {name!r} missing")
    return macro_parameters(
        history["strain"].values, history["stress"].values, history["step"].values
    )
