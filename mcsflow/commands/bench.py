"""`mcsflow bench`: benchmarks (`mcsflow bench engine ...`)."""

from __future__ import annotations

from pathlib import Path

import typer

from mcsflow.commands._common import cli_errors, print_json
from mcsflow.errors import ConfigError


def register(app: typer.Typer) -> None:
    """Add the `bench` command group to the CLI."""
    bench = typer.Typer(name="bench", help="Benchmarks (engine).", no_args_is_help=True)

    @bench.command("engine")
    @cli_errors
    def engine(
        n: int = typer.Option(40_000, "--n", help="number of discs (ignored with --packing)"),
        steps: int = typer.Option(1000, "--steps", help="timed steps"),
        threads: int = typer.Option(2, "--threads", help="numba threads (0 = all cores)"),
        packing: Path | None = typer.Option(
            None, "--packing", help="x y r packing file (e.g. shared/peers/data/packing_N.txt)"
        ),
        as_json: bool = typer.Option(False, "--json", help="print one JSON line"),
    ) -> None:
        """Standard bonded workload: N discs, all touching pairs bonded, platen compression."""
        if steps < 1:
            raise ConfigError("--steps: must be at least 1")
        if threads < 0:
            raise ConfigError("--threads: must be >= 0")
        if packing is None and n < 2:
            raise ConfigError("--n: must be at least 2")
        from mcsflow.engine.benchmark import run_benchmark

        res = run_benchmark(None if packing else n, steps, threads, packing)
        if as_json:
            print_json(res.as_json())
            return
        typer.echo(
            f"engine: {res.n} discs, {res.bonds} bonds, {res.steps} steps, "
            f"{res.threads} threads: {res.seconds:.3f} s"
        )
        typer.echo(f"  particle-steps/s {res.particle_steps_per_s:.4g}")
        typer.echo(f"  contact-steps/s  {res.contact_steps_per_s:.4g}")
        typer.echo(f"  contacts/particle {res.contacts_per_particle:.3f}, rebuilds {res.rebuilds}")

    app.add_typer(bench)
