"""Shared fixture of the workflow tests: one synthetic run store (known answers, no DEM)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.analysis.synthetic_store import build_store


@pytest.fixture(scope="session")
def synthetic_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The synthetic run store of ``tests/analysis/synthetic_store.py`` (read only here)."""
    out = tmp_path_factory.mktemp("synthetic") / "run.zarr"
    return build_store(out, rng=np.random.default_rng(20261215))
