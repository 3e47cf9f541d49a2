"""`mcsflow bench`: benchmarks (engine, ...)."""

from __future__ import annotations

import typer

from mcsflow.commands._common import register_not_built


def register(app: typer.Typer) -> None:
    """Add the `bench` command to the CLI."""
    register_not_built(app, "bench", "Benchmarks (engine, ...).", "issue 3, DEM engine")
