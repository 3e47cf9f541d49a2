"""A command that is not built yet says so in one line and exits 2 (never pretends to work)."""

from __future__ import annotations

import typer
from typer.testing import CliRunner

from mcsflow.commands._common import register_not_built


def test_not_built_command_says_so() -> None:
    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """Test app."""

    register_not_built(app, "frobnicate", "Frobnicate a store.", "issue 99")
    r = CliRunner().invoke(app, ["frobnicate", "x.zarr", "--fast"])
    assert r.exit_code == 2
    assert r.stderr == "error: mcsflow frobnicate: not built yet (issue 99)\n"
    assert r.stdout == ""


def test_not_built_command_says_so_in_the_help_listing() -> None:
    from mcsflow.cli import app

    r = CliRunner().invoke(app, ["--help"], env={"COLUMNS": "200"})
    assert r.exit_code == 0
    for name in ("ensemble", "calibrate"):
        line = next(ln for ln in r.stdout.splitlines() if f" {name} " in ln)
        assert "(not built yet)" in line
