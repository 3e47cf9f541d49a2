"""`mcsflow check`: validate a study file and print the resolved values."""

from __future__ import annotations

import typer

from mcsflow.commands._common import register_not_built


def register(app: typer.Typer) -> None:
    """Add the `check` command to the CLI."""
    register_not_built(app, "check", "Validate a study file.", "being built")
