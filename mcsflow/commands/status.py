"""`mcsflow status`: where a run store stands, read while the run writes it."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from mcsflow.commands._common import cli_errors, print_json

if TYPE_CHECKING:
    from mcsflow.io.status import RunStatus


def status_line(st: RunStatus) -> str:
    """One line: finished or not, the latest sample and the peak so far (as the run's own
    progress lines), when the history was last written and, unfinished, the last checkpoint."""
    from mcsflow.loading.progress import sample_line

    state = "finished" if st.complete else "not finished"
    if st.step is None:
        return f"{st.path}: {state}; no history sample yet"
    line = sample_line(st)
    when = (st.updated_utc or "").replace("T", " ").replace("+00:00", " UTC")
    tail = [f"history written {when}"]
    if not st.complete:
        ck = st.checkpoint_step
        tail.append(f"last checkpoint at step {ck}" if ck is not None else "no checkpoint yet")
    return f"{st.path}: {state}; {line}; " + "; ".join(tail)


def register(app: typer.Typer) -> None:
    """Add the `status` command to the CLI."""

    @app.command("status")
    @cli_errors
    def status(
        store: Path = typer.Argument(..., help="run store (a .zarr folder), finished or running"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
    ) -> None:
        """Where a run stands: step, strain, stress, peak so far, cracks, last checkpoint."""
        from mcsflow.io.status import run_status

        st = run_status(store)
        if as_json:
            print_json(st.as_dict())
        else:
            typer.echo(status_line(st))
