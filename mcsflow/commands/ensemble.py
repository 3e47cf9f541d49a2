"""`mcsflow ensemble`: seed ensembles on Dask."""

from __future__ import annotations

import contextlib
from pathlib import Path

import typer

from mcsflow.commands._common import (
    FIRST_SEED,
    RETRIES,
    SCHEDULER,
    THREADS,
    WORKERS,
    cli_errors,
    print_json,
)

HEADLINE = ("peak_stress", "modulus", "peak_strain")


def register(app: typer.Typer) -> None:
    """Add the `ensemble` command to the CLI."""

    @app.command(
        "ensemble",
        help="Run K specimen seeds of a study (each on P loading paths) on Dask; summarise them.",
    )
    @cli_errors
    def ensemble(
        config: Path = typer.Argument(..., help="study file (TOML)"),
        seeds: int = typer.Option(..., "--seeds", min=1, help="number of specimen seeds K"),
        paths: int = typer.Option(
            1,
            "--paths",
            min=1,
            help="loading paths P of every specimen (study.perturbation, from the study's own "
            "on): K x P members, and the spread between the paths of one specimen",
        ),
        out: Path = typer.Option(..., "--out", help="ensemble folder (one run store per member)"),
        scale: float | None = typer.Option(None, "--scale", help="override geometry.scale"),
        first_seed: int | None = FIRST_SEED,
        workers: int | None = WORKERS,
        scheduler: str | None = SCHEDULER,
        threads: int | None = THREADS,
        retries: int = RETRIES,
        as_json: bool = typer.Option(False, "--json", help="last line: the summary as JSON"),
    ) -> None:
        """Run K realisations (specimen seed varied; with --paths, P loading paths of each)
        into OUT and print their statistics."""
        from mcsflow.calibrate.cluster import ClusterSpec, dask_client
        from mcsflow.calibrate.ensemble import finished_members, run_ensemble, seeds_for
        from mcsflow.config import load_study

        study = load_study(config).with_overrides(**{"geometry.scale": scale})
        spec = ClusterSpec(workers=workers, scheduler=scheduler, threads=threads, retries=retries)
        members = seeds_for(study, seeds, first_seed)
        finished = finished_members(study, members, out, paths)

        def log(msg: str) -> None:
            if not as_json:
                typer.echo(msg, err=True)

        # nothing to run (a rerun of a finished ensemble): no cluster is started
        pending = len(finished) < seeds * paths
        cluster = dask_client(spec) if pending else contextlib.nullcontext(None)
        with cluster as client:
            res = run_ensemble(
                study,
                members,
                out,
                client,
                paths=paths,
                threads=spec.member_threads(),
                retries=retries,
                log=log,
                finished=finished,
            )
        s = res.summary
        if as_json:
            line = {"out": str(out), "members": s["members"], "ok": s["ok"]}
            line |= {"failed": s["failed"], "reused": s["reused"]}
            line |= {k: s[k] for k in HEADLINE}
            line |= {k: s[k] for k in s if k not in line and isinstance(s[k], dict)}
            print_json(line)
        else:
            for ln in res.lines():
                typer.echo(ln)
            typer.echo(f"ensemble: {out / 'ensemble.zarr'}; band: {out / 'ensemble_band.png'}")
        if s["ok"] == 0:
            raise typer.Exit(1)
