"""`mcsflow ensemble`: seed ensembles on Dask."""

from __future__ import annotations

import typer

from mcsflow.commands._common import register_not_built


def register(app: typer.Typer) -> None:
    """Add the `ensemble` command to the CLI."""
    register_not_built(app, "ensemble", "Seed ensembles on Dask.", "calibration issue")
