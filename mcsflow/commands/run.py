"""`mcsflow run`: run a uniaxial compression test into a Zarr run store."""

from __future__ import annotations

import typer

from mcsflow.commands._common import register_not_built


def register(app: typer.Typer) -> None:
    """Add the `run` command to the CLI."""
    register_not_built(
        app, "run", "Run a uniaxial compression test into a Zarr run store.", "issue 5, run store"
    )
