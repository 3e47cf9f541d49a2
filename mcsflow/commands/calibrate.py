"""`mcsflow calibrate`: automated calibration against lab targets."""

from __future__ import annotations

import typer

from mcsflow.commands._common import register_not_built


def register(app: typer.Typer) -> None:
    """Add the `calibrate` command to the CLI."""
    register_not_built(
        app, "calibrate", "Automated calibration against lab targets.", "calibration issue"
    )
