"""`mcsflow run`: a uniaxial compression test streamed into a Zarr run store."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from mcsflow.commands._common import cli_errors, fail, print_json

#: Exit code after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


def register(app: typer.Typer) -> None:
    """Add the `run` command to the CLI."""

    @app.command("run")
    @cli_errors
    def run(
        config: Path = typer.Argument(..., help="study file (TOML)"),
        out: Path = typer.Option(..., "--out", help="run store to write (Zarr v3 folder)"),
        specimen: Path | None = typer.Option(
            None, "--specimen", help="specimen store from `mcsflow generate` (default: generate)"
        ),
        scale: float | None = typer.Option(None, "--scale", help="override geometry.scale"),
        seed: int | None = typer.Option(None, "--seed", help="override study.seed"),
        perturbation: int | None = typer.Option(
            None,
            "--perturbation",
            help="override study.perturbation: loading path K of the specimen (0: as built)",
        ),
        threads: int | None = typer.Option(None, "--threads", help="override engine.threads"),
        resume: bool = typer.Option(False, "--resume", help="continue from the last checkpoint"),
        overwrite: bool = typer.Option(False, "--overwrite", help="replace an existing store"),
        as_json: bool = typer.Option(False, "--json", help="last line: the summary as JSON"),
        progress_every: float = typer.Option(
            60.0,
            "--progress-every",
            help="when stderr is not a terminal (a log file): a progress line every S seconds",
        ),
    ) -> None:
        """Run the uniaxial compression test of the study into a run store."""
        from mcsflow.config import load_study
        from mcsflow.runner import config_from_store, resume_run, start_run

        log = _logger(as_json)
        if not progress_every >= 0.0:
            raise fail(f"--progress-every: must be >= 0 seconds, got {progress_every}")
        if resume and overwrite:
            raise fail("--resume and --overwrite: give one of them")
        try:
            if resume and not _has_store(out):
                # killed before its store existed (during genesis): nothing to resume yet
                typer.echo(f"{out}: no run store yet; starting the run", err=True)
                resume = False
                overwrite = out.exists()  # an empty folder left behind
            if resume:
                from mcsflow.io import RunStore

                RunStore.check_resumable(out)  # another store layout: refused before all else
                load_study(config)  # the file must still be valid; the stored config is used
                study = config_from_store(out)
                study = study.with_overrides(**{"engine.threads": threads})
                job = resume_run(study, out, log=log)
            else:
                study = load_study(config)
                study = study.with_overrides(
                    **{
                        "geometry.scale": scale,
                        "study.seed": seed,
                        "study.perturbation": perturbation,
                        "engine.threads": threads,
                    }
                )
                job = start_run(study, out, specimen=specimen, overwrite=overwrite, log=log)
        except KeyboardInterrupt:
            typer.echo("interrupted before loading started: no run store kept", err=True)
            raise typer.Exit(EXIT_INTERRUPTED) from None
        try:
            with _progress(job, quiet=as_json, every=progress_every) as progress:
                summary = job.run(progress)
        except KeyboardInterrupt:
            typer.echo(
                f"interrupted at step {job.sim.step}: checkpoint saved; continue with "
                f"`mcsflow run {config} --out {out} --resume`",
                err=True,
            )
            raise typer.Exit(EXIT_INTERRUPTED) from None
        if as_json:
            print_json(summary.as_dict())
        else:
            typer.echo(summary.paragraph())
            typer.echo(f"run store: {out}")


def _has_store(out: Path) -> bool:
    """Whether ``out`` holds (the start of) a run store; a missing or empty folder does not."""
    if not out.exists():
        return False
    return not (out.is_dir() and not any(out.iterdir()))


def _logger(quiet: bool):  # type: ignore[no-untyped-def]
    def log(msg: str) -> None:
        if not quiet:
            typer.echo(msg, err=True)

    return log


class _progress:
    """Progress on stderr: on a terminal a rich bar (strain, stress, cracks, steps/s, ETA to the
    strain limit); otherwise (a log file, a batch job) a plain line every ``every`` seconds."""

    def __init__(self, job, *, quiet: bool, every: float) -> None:  # type: ignore[no-untyped-def]
        self.job = job
        self.quiet = quiet
        self.every = every
        self.bar = None
        self.task = None

    def __enter__(self):  # type: ignore[no-untyped-def]
        if self.quiet:
            return None
        if not sys.stderr.isatty():
            from mcsflow.loading.progress import ProgressLog

            plain = ProgressLog(lambda line: typer.echo(line, err=True), self.every)
            return lambda p, rate: plain.sample(p)
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        self.bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.fields[info]}"),
            TimeElapsedColumn(),
            transient=False,
            redirect_stdout=False,
            console=Console(stderr=True),
        )
        limit = self.job.study.loading.strain_limit
        self.bar.start()
        self.task = self.bar.add_task("compressing", total=limit, info="")
        state = {"rate": 0.0}

        def update(p, rate: float) -> None:  # type: ignore[no-untyped-def]
            state["rate"] = 0.8 * state["rate"] + 0.2 * rate if state["rate"] else rate
            steps_left = 0.0
            if p.strain > 0 and p.step > 0:
                steps_left = (limit - p.strain) / (p.strain / p.step)
            eta = steps_left / state["rate"] if state["rate"] else float("nan")
            info = (
                f"ε {p.strain * 1e3:6.3f} ‰  σ {p.stress / 1e6:6.3f} MPa  "
                f"cracks {p.cracks_tensile + p.cracks_shear:6d}  "
                f"{state['rate']:7.0f} steps/s  ETA ≤ {eta:5.0f} s"
            )
            self.bar.update(self.task, completed=min(p.strain, limit), info=info)

        return update

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()
            sys.stderr.flush()
