"""Monitoring points: names and targets from the stored config, steps from snapshots/history."""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from mcsflow.analysis import monitoring_points
from mcsflow.analysis.points import step_at_strain, target_strains
from tests.analysis.synthetic_store import history_rows


def tree(config: dict | None, snaps: dict[str, dict] | None = None) -> xr.DataTree:
    hist = xr.Dataset({k: ("sample", v) for k, v in history_rows().items()})
    nodes: dict[str, xr.Dataset] = {
        "/": xr.Dataset(attrs={"config": json.dumps(config)} if config is not None else {}),
        "/history": hist,
    }
    for name, attrs in (snaps or {}).items():
        nodes[f"/snapshots/{name}"] = xr.Dataset(attrs=attrs)
    return xr.DataTree.from_dict(nodes)


def test_targets_from_config_and_default() -> None:
    t = tree({"loading": {"monitoring_strains": [1e-3, 2.5e-3]}})
    assert target_strains(t) == {"A": 1e-3, "B": 2.5e-3}
    assert list(target_strains(tree(None))) == ["A", "B", "C", "D", "E"]


def test_steps_from_history_and_snapshot() -> None:
    snap = {"step": 4321, "strain": 2.01e-3, "stress": 4e6}
    t = tree({"loading": {"monitoring_strains": [1e-3, 2e-3, 9e-3]}}, {"B": snap})
    a, b, c = monitoring_points(t)
    assert (a.step, a.has_snapshot) == (2000, False)  # 1e-3 / (5e-7 per step)
    assert (b.step, b.strain, b.has_snapshot) == (4321, 2.01e-3, True)
    assert not c.reached and c.step == -1


def test_step_at_strain_first_sample_reaching() -> None:
    hist = xr.Dataset({k: ("sample", v) for k, v in history_rows().items()})
    step, strain, _ = step_at_strain(hist, 1.01e-3)
    assert step == 2050 and np.isclose(strain, 1.025e-3)


def test_peak_and_final_snapshots_follow_as_extra_points() -> None:
    snaps = {
        "final": {"step": 9000, "strain": 4.5e-3, "stress": 3e6},
        "peak": {"step": 6800, "strain": 3.4e-3, "stress": 4.8e6},
    }
    t = tree({"loading": {"monitoring_strains": [1e-3]}}, snaps)
    names = [p.name for p in monitoring_points(t)]
    assert names == ["A", "peak", "final"]
    assert monitoring_points(t)[1].target_strain == 3.4e-3
    assert [p.name for p in monitoring_points(t, extra=False)] == ["A"]
