"""The ``mcsflow`` command line.

Each subcommand lives in ``mcsflow.commands.<name>`` and registers itself; user errors print
one line on stderr and exit with code 2 (see :mod:`mcsflow.commands._common`).
"""

from __future__ import annotations

import importlib

import typer

from mcsflow import __version__
from mcsflow.commands import COMMANDS

app = typer.Typer(
    name="mcsflow",
    help="Bonded DEM of microbial cemented sand with moment-tensor acoustic emission.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"mcsflow {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Bonded DEM of microbial cemented sand with moment-tensor acoustic emission."""


for _name in COMMANDS:
    importlib.import_module(f"mcsflow.commands.{_name}").register(app)


def main() -> None:
    """Entry point of the ``mcsflow`` console script."""
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
