"""Macro response of a compression test from its sampled stress-strain path (Table 3 of the paper).

- σ_p: the largest axial stress [Pa]; ε_p: the axial strain at that sample [1];
- E₅₀: the secant modulus at half the peak [Pa], E₅₀ = 0.5 σ_p / ε₅₀, with ε₅₀ the strain at
  which the pre-peak path first reaches 0.5 σ_p (linear interpolation between the two samples
  around it). The secant is used because it needs no fitting window and is what the uniaxial
  tests of rock and cemented sand report as E₅₀.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True, slots=True)
class MacroResponse:
    """Peak stress [Pa], strain at peak [1], secant modulus at 50 % of the peak [Pa]."""

    peak_stress: float
    peak_strain: float
    e50: float


def macro_response(strain: npt.ArrayLike, stress: npt.ArrayLike) -> MacroResponse:
    """σ_p, ε_p and E₅₀ of a sampled path (1-D arrays of one length, strain increasing)."""
    e = np.asarray(strain, dtype=np.float64)
    s = np.asarray(stress, dtype=np.float64)
    if e.ndim != 1 or e.shape != s.shape or e.size < 2:
        raise ValueError("strain and stress: 1-D arrays of one length >= 2")
    k = int(np.argmax(s))
    sp, ep = float(s[k]), float(e[k])
    half = 0.5 * sp
    above = np.flatnonzero(s[: k + 1] >= half)
    m = int(above[0])
    if m == 0:
        e50 = float(e[0])
    else:
        s0, s1, e0, e1 = s[m - 1], s[m], e[m - 1], e[m]
        e50 = float(e0 + (half - s0) * (e1 - e0) / (s1 - s0))
    return MacroResponse(sp, ep, half / e50 if e50 > 0 else float("nan"))
