"""`mcsflow report`: figures and Table 3 parameters of an analysed run."""

from __future__ import annotations

import typer

from mcsflow.commands._common import register_not_built


def register(app: typer.Typer) -> None:
    """Add the `report` command to the CLI."""
    register_not_built(
        app, "report", "Figures and Table 3 parameters of an analysed run.", "analytics issue"
    )
