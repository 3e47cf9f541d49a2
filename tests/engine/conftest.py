"""Shared fixtures of the engine tests."""

from __future__ import annotations

import pytest

from mcsflow.materials import MaterialTable, load_table


@pytest.fixture(scope="session")
def table() -> MaterialTable:
    """The shipped Table 2 (sand-sand E* = 1.5 GPa, κ* = 1.2, μ = 0.7; wall μ = 0)."""
    return load_table()
