"""`mcsflow calibrate`: automated calibration against lab targets."""

from __future__ import annotations

from pathlib import Path

import typer

# the Dask options of commands/ensemble.py too: typer reads each one from the signature
from mcsflow.commands._common import (
    FIRST_SEED,
    RETRIES,
    SCHEDULER,
    THREADS,
    WORKERS,
    cli_errors,
    print_json,
)


def register(app: typer.Typer) -> None:
    """Add the `calibrate` command to the CLI."""

    @app.command(
        "calibrate", help="Search the micro-parameters until seed-ensemble means meet targets."
    )
    @cli_errors
    def calibrate(
        config: Path = typer.Argument(..., help="study file (TOML)"),
        target: list[str] = typer.Option(
            ..., "--target", help="NAME=VALUE in SI units (peak_stress, modulus, peak_strain)"
        ),
        out: Path = typer.Option(..., "--out", help="calibration folder"),
        vary: list[str] = typer.Option(
            ["stiffness", "strength"],
            "--vary",
            help="a scaling (stiffness, strength) or a study key as KEY=LOW:HIGH; repeatable",
        ),
        scale: list[float] = typer.Option(
            [], "--scale", help="specimen scale of the evaluations; repeat for a ladder of sizes"
        ),
        seeds: int = typer.Option(3, "--seeds", min=1, help="specimens of each evaluation"),
        paths: int = typer.Option(
            1,
            "--paths",
            min=1,
            help="loading paths of every specimen (study.perturbation): seeds x paths members "
            "an evaluation; the means and their errors come from the specimens' means",
        ),
        first_seed: int | None = FIRST_SEED,
        tol: float = typer.Option(0.03, "--tol", help="relative tolerance on every target"),
        max_evals: list[int] = typer.Option(
            [4], "--max-evals", help="evaluations per scale (one number or one per --scale)"
        ),
        workers: int | None = WORKERS,
        scheduler: str | None = SCHEDULER,
        threads: int | None = THREADS,
        retries: int = RETRIES,
        as_json: bool = typer.Option(False, "--json", help="last line: the result as JSON"),
    ) -> None:
        """Calibrate the study; writes calibrated.toml, history.zarr and calibration.json."""
        from mcsflow.calibrate.calibration import calibrate_study, parse_target
        from mcsflow.calibrate.cluster import ClusterSpec, dask_client
        from mcsflow.calibrate.parameters import SCALINGS, ShapeParameter
        from mcsflow.config import load_study
        from mcsflow.errors import ConfigError

        study = load_study(config)
        targets = dict(parse_target(t) for t in target)
        scalings = [v for v in vary if v in SCALINGS]
        shape = [ShapeParameter.parse(v) for v in vary if v not in SCALINGS]
        if not scalings and not shape:
            raise ConfigError("--vary: nothing to vary")
        if not 0 < tol < 1:
            raise ConfigError(f"--tol {tol}: must be in (0, 1)")
        scales = list(scale) or [study.geometry.scale]
        if len(max_evals) not in (1, len(scales)) or min(max_evals) < 1:
            raise ConfigError("--max-evals: one number >= 1, or one per --scale")
        spec = ClusterSpec(workers=workers, scheduler=scheduler, threads=threads, retries=retries)

        def log(msg: str) -> None:
            if not as_json:
                typer.echo(msg, err=True)

        with dask_client(spec) as client:
            res = calibrate_study(
                study,
                targets,
                out,
                client,
                scales=scales,
                seeds=seeds,
                paths=paths,
                first_seed=first_seed,
                scalings=scalings,
                shape=shape,
                tol=tol,
                max_evals=max_evals,
                threads=spec.member_threads(),
                retries=retries,
                log=log,
            )
        r = res.report
        if as_json:
            keys = ("scale", "seeds", "paths", "evaluations", "converged", "message")
            keys += ("factors", "shape")
            line = {"out": str(out), **{k: r[k] for k in keys}, "comparison": r["comparison"]}
            print_json(line)
        else:
            for ln in res.lines():
                typer.echo(ln)
            typer.echo(f"calibrated study: {out / 'calibrated.toml'}")
