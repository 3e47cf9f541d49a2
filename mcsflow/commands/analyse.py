"""`mcsflow analyse`: build the AE event catalog of a run store."""

from __future__ import annotations

import typer

from mcsflow.commands._common import register_not_built


def register(app: typer.Typer) -> None:
    """Add the `analyse` command to the CLI."""
    register_not_built(
        app, "analyse", "Build the AE event catalog of a run store.", "issue 6, acoustic emission"
    )
