"""Shared CLI plumbing: one-line errors with exit code 2, JSON output, shared options."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar

import typer

from mcsflow.errors import McsflowError

P = ParamSpec("P")
R = TypeVar("R")

EXIT_USAGE = 2

# options of the commands that run seed ensembles on Dask (ensemble, calibrate)
FIRST_SEED = typer.Option(
    None, "--first-seed", help="seed of the first member (default: study.seed)"
)
WORKERS = typer.Option(
    None, "--workers", help="LocalCluster workers on 127.0.0.1 (default: one per core)"
)
SCHEDULER = typer.Option(
    None, "--scheduler", help="address of a running Dask scheduler (tcp://host:port)"
)
THREADS = typer.Option(
    None, "--threads", help="numba threads per member (default: cores / workers)"
)
RETRIES = typer.Option(2, "--retries", help="retries of a failing member")


def fail(message: str) -> typer.Exit:
    """Print ``error: message`` on stderr and return the exit (code 2) to raise."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(EXIT_USAGE)


def cli_errors(fn: Callable[P, R]) -> Callable[P, R]:
    """Turn :class:`McsflowError` (user errors) into one stderr line and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return fn(*args, **kwargs)
        except McsflowError as err:
            raise fail(str(err)) from None

    return wrapper


def print_json(obj: Any) -> None:
    """Print one JSON object on one line of stdout (machine-readable last line)."""
    sys.stdout.write(json.dumps(obj, sort_keys=False) + "\n")
    sys.stdout.flush()
