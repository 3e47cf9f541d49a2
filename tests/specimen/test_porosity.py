"""Window porosity by rasterisation against exact areas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.specimen.porosity import window_porosity


def test_single_disc_in_window() -> None:
    walls = np.array([0.0, 1.0, 0.0, 1.0])
    p = window_porosity(np.array([0.5]), np.array([0.5]), np.array([0.2]), walls, 0.1, 1e-3)
    # window 0.8 x 0.8 holds the whole disc of area pi 0.04
    assert p == pytest.approx(1 - math.pi * 0.04 / 0.64, abs=1e-3)


def test_disc_cut_by_window_edge_and_overlap_counted_once() -> None:
    walls = np.array([0.0, 2.0, 0.0, 2.0])
    # two identical discs on top of each other, centred on the window's left edge x = 0.5
    x, y, r = np.array([0.5, 0.5]), np.array([1.0, 1.0]), np.array([0.3, 0.3])
    p = window_porosity(x, y, r, walls, 0.5, 1e-3)
    assert p == pytest.approx(1 - 0.5 * math.pi * 0.09 / 1.0, abs=1e-3)
