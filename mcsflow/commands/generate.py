"""`mcsflow generate`: generate a specimen store from a study file."""

from __future__ import annotations

import typer

from mcsflow.commands._common import register_not_built


def register(app: typer.Typer) -> None:
    """Add the `generate` command to the CLI."""
    register_not_built(
        app, "generate", "Generate a specimen store from a study file.", "issue 4, specimen genesis"
    )
