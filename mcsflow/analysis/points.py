"""Monitoring points A-E (Figs 5-7): names, target strains and the step each one maps to.

The targets come from the study's ``loading.monitoring_strains`` (root attr ``config``), named
A, B, C ... in order (the paper's defaults: 1.0, 2.0, 3.0, 3.4, 3.6 per mille). The step of a
point is the step of its snapshot (``snapshots/<name>`` attrs) when the store has one, else the
first ``history`` sample whose strain reaches the target (-1 if the run never got there).
The ``peak`` and ``final`` snapshots follow as extra points when the store has them.
"""

from __future__ import annotations

import json
import string
from dataclasses import dataclass

import numpy as np
import xarray as xr

from mcsflow.analysis import reference

#: Snapshots shown after the monitoring points when the store has them.
EXTRA_POINTS = ("peak", "final")


@dataclass(frozen=True, slots=True)
class MonitoringPoint:
    """One monitoring point: name, target strain [1], reached step, strain and stress [Pa]."""

    name: str
    target_strain: float
    step: int
    strain: float
    stress: float
    has_snapshot: bool

    @property
    def reached(self) -> bool:
        """True if the run got to this strain."""
        return self.step >= 0


def target_strains(tree: xr.DataTree) -> dict[str, float]:
    """Monitoring strains by point name, from the stored study (paper defaults if absent)."""
    text = tree.attrs.get("config")
    strains: list[float] | None = None
    if isinstance(text, str):
        try:
            cfg = json.loads(text)
            raw = cfg.get("loading", {}).get("monitoring_strains")
            if raw is not None:
                strains = [float(s) for s in raw]
        except (ValueError, AttributeError, TypeError):
            strains = None
    if strains is None:
        return dict(reference.MONITORING_STRAINS)
    return {string.ascii_uppercase[k]: s for k, s in enumerate(strains)}


def step_at_strain(history: xr.Dataset, strain: float) -> tuple[int, float, float]:
    """(step, strain, stress) of the first history sample with strain >= ``strain``, or -1."""
    e = np.asarray(history["strain"].values, dtype=np.float64)
    hit = np.nonzero(e >= strain)[0]
    if hit.size == 0:
        return -1, float("nan"), float("nan")
    k = int(hit[0])
    return (
        int(history["step"].values[k]),
        float(e[k]),
        float(history["stress"].values[k]),
    )


def monitoring_points(tree: xr.DataTree, *, extra: bool = True) -> list[MonitoringPoint]:
    """The run's monitoring points in strain order (see the module docstring).

    With ``extra`` the ``peak`` and ``final`` snapshots, when present, follow A-E (their target
    strain is their snapshot strain), so the force chains and Mw maps also show the peak and the
    end of the test (a run whose peak comes later than E still gets a full map).
    """
    history = tree["history"].to_dataset()
    snaps = tree["snapshots"].children if "snapshots" in tree.children else {}
    out: list[MonitoringPoint] = []
    for name, target in target_strains(tree).items():
        if name in snaps:
            a = snaps[name].attrs
            out.append(
                MonitoringPoint(
                    name, target, int(a["step"]), float(a["strain"]), float(a["stress"]), True
                )
            )
        else:
            step, strain, stress = step_at_strain(history, target)
            out.append(MonitoringPoint(name, target, step, strain, stress, False))
    if extra:
        for name in EXTRA_POINTS:
            if name in snaps:
                a = snaps[name].attrs
                e = float(a["strain"])
                out.append(MonitoringPoint(name, e, int(a["step"]), e, float(a["stress"]), True))
    return out
