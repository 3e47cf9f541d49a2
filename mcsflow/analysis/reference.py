"""The paper's section-4 numbers, for side-by-side comparison in reports and tests.

Source: ``/work/shared/reference/paper-equations.md`` section 5 (the paper's Table 3, eq 22,
Figs 6-8). Units SI unless the key says otherwise.
"""

from __future__ import annotations

import math
from typing import Final

#: Table 3 (the printed "%" of the peak strain is per mille: sigma_p / E = 3.4e-3).
TABLE3: Final[dict[str, dict[str, float]]] = {
    "peak_stress": {"physical": 4.61e6, "numerical": 4.80e6},  # Pa
    "modulus": {"physical": 1.32e9, "numerical": 1.42e9},  # Pa
    "peak_strain": {"physical": 3.5e-3, "numerical": 3.4e-3},  # 1
}

#: Monitoring points A-E of Figs 5-6 (axial strain, 1).
MONITORING_STRAINS: Final[dict[str, float]] = {
    "A": 1.0e-3,
    "B": 2.0e-3,
    "C": 3.0e-3,
    "D": 3.4e-3,
    "E": 3.6e-3,
}

#: Eq 22 as printed: y = a + b exp((x + c) / d), x = time step, y = crack count.
EQ22: Final[dict[str, float]] = {"a": -37.65, "b": 0.056, "c": 1721.5, "d": 16402.1, "r2": 0.992}

#: The identifiable amplitude of eq 22: B = b exp(c / d).
EQ22_B: Final[float] = EQ22["b"] * math.exp(EQ22["c"] / EQ22["d"])

#: Contact forces of Fig 6 (N per metre of thickness).
FORCES: Final[dict[str, float]] = {"before_cracking": 0.5e3, "band_low": 0.5e3, "band_high": 2.5e3}

#: Moment magnitudes of Figs 7-8.
MW: Final[dict[str, float]] = {
    "range_low": -7.6,
    "range_high": -6.1,
    "most_likely_low": -6.8,
    "most_likely_high": -6.6,
}
