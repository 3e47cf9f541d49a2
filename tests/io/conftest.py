"""Fixtures of the run-store tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # for iohelpers (tests/io is no package: `io`)

from iohelpers import CONFIG_JSON

from mcsflow.io import RunStore


@pytest.fixture
def store(tmp_path: Path) -> RunStore:
    """A fresh store with tiny chunks (16 rows; ae_taps shards of 4 chunks)."""
    s = RunStore.create(
        tmp_path / "run.zarr",
        config_json=CONFIG_JSON,
        seed=7,
        attrs={"scale": 0.1},
        chunk_rows=16,
        shard_chunks={"ae_taps": 4},
    )
    s.set_group_attrs("ae_taps", window_max=20, timestep=1e-7)
    return s
