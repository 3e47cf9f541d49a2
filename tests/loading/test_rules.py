"""Stop rule and monitoring points of the compression test."""

from __future__ import annotations

import numpy as np
import pytest

from mcsflow.loading.rules import MonitoringPoints, StopRule


def _path() -> tuple[np.ndarray, np.ndarray]:
    strain = np.linspace(0.0, 0.006, 601)
    stress = 4.8e6 * np.sin(np.pi * strain / 0.0068)  # peak 4.8 MPa at 3.4 per mille
    return strain, stress


def test_stop_after_peak_at_fraction() -> None:
    strain, stress = _path()
    rule = StopRule(fraction=0.7, strain_limit=0.01)
    stop_at = None
    for k, (e, s) in enumerate(zip(strain, stress, strict=True)):
        if rule.update(k, e, s):
            stop_at = k
            break
    assert rule.reason == "post_peak"
    assert rule.peak_strain == pytest.approx(0.0034, abs=1e-5)
    assert rule.peak_stress == pytest.approx(4.8e6, rel=1e-4)
    assert stop_at is not None
    assert stress[stop_at] < 0.7 * rule.peak_stress <= stress[stop_at - 1]


def test_strain_limit_and_stickiness() -> None:
    rule = StopRule(fraction=0.7, strain_limit=0.002)
    assert rule.update(0, 0.001, 1e6) is None
    assert rule.update(1, 0.002, 2e6) == "strain_limit"
    assert rule.update(2, 0.0021, 3e6) == "strain_limit"


def test_monitoring_points_each_once() -> None:
    mp = MonitoringPoints((1e-3, 2e-3, 3e-3, 3.4e-3, 3.6e-3))
    assert mp.due(0.5e-3) == []
    assert mp.due(1.0e-3) == ["A"]
    assert mp.due(1.5e-3) == []
    assert mp.due(3.5e-3) == ["B", "C", "D"]
    assert mp.done == 4
    again = MonitoringPoints((1e-3, 2e-3, 3e-3, 3.4e-3, 3.6e-3))
    again.restore(mp.done)
    assert again.due(4e-3) == ["E"]
    assert mp.strain_of("D") == 3.4e-3
    with pytest.raises(ValueError):
        MonitoringPoints((1e-3,), labels=("A", "B"))


def test_start_transient_does_not_count_as_failure() -> None:
    """A platen-start stress wave (early maximum, then a dip) must not stop the test."""
    strain = np.linspace(0.0, 0.006, 601)
    stress = 4.8e6 * np.sin(np.pi * strain / 0.0068)
    early = strain < 2e-4
    stress[early] = 0.4e6 * np.sin(np.pi * strain[early] / 2e-4) ** 2 + 1e3  # wave, then a dip
    naive = StopRule(fraction=0.7, strain_limit=0.01)
    armed = StopRule(fraction=0.7, strain_limit=0.01, min_strain=1e-3)
    stop_naive = stop_armed = None
    for k, (e, s) in enumerate(zip(strain, stress, strict=True)):
        if stop_naive is None and naive.update(k, e, s):
            stop_naive = e
        if stop_armed is None and armed.update(k, e, s):
            stop_armed = e
    assert stop_naive is not None and stop_naive < 2e-4  # the naive rule stops on the wave
    assert armed.reason == "post_peak"
    assert armed.peak_strain == pytest.approx(0.0034, abs=1e-5)
    assert stop_armed is not None and stop_armed > armed.peak_strain
