"""`mcsflow analyse`: build the AE event catalog of a run store (issue 6)."""

from __future__ import annotations

from pathlib import Path

import typer

from mcsflow.commands._common import cli_errors, print_json


def register(app: typer.Typer) -> None:
    """Add the `analyse` command to the CLI."""

    @app.command("analyse", help="Build the AE event catalog (events group) of a run store.")
    @cli_errors
    def analyse(
        store: Path = typer.Argument(..., help="run store (a .zarr folder)"),
        workers: int | None = typer.Option(
            None,
            "--workers",
            min=0,
            help="Dask LocalCluster workers on 127.0.0.1 (default: one per core; 0: in-process)",
        ),
        scheduler: str | None = typer.Option(
            None, "--scheduler", help="address of a running Dask scheduler (tcp://host:port)"
        ),
        study: Path | None = typer.Option(
            None, "--study", help="take the [ae] rules from this study file instead of the store"
        ),
        window: str | None = typer.Option(None, help="crack duration: shear_wave, steps, time"),
        window_steps: int | None = typer.Option(None, help="window length when window=steps"),
        window_time: float | None = typer.Option(None, help="window length [s] when window=time"),
        cluster: str | None = typer.Option(None, help="join rule: shared_disc, contact, distance"),
        cluster_radii: float | None = typer.Option(None, help="distance rule radius multiple"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON summary line"),
    ) -> None:
        from mcsflow.ae.run import analyse_run, resolve_config, summarise
        from mcsflow.config.study import load_study
        from mcsflow.errors import ConfigError

        if workers is not None and scheduler is not None:
            raise ConfigError("--workers and --scheduler: give one of them, not both")
        base = load_study(study).ae if study is not None else None
        overrides = {
            "window": window,
            "window_steps": window_steps,
            "window_time": window_time,
            "cluster": cluster,
            "cluster_radii": cluster_radii,
        }
        cfg = resolve_config(store, base, overrides)
        ds = analyse_run(store, cfg, workers=workers, scheduler=scheduler)
        s = summarise(store, ds, cfg)
        if as_json:
            print_json(
                {
                    "store": s.store,
                    "n_cracks": s.n_cracks,
                    "n_events": s.n_events,
                    "mw_min": s.mw_min,
                    "mw_max": s.mw_max,
                    "ae": cfg.model_dump(mode="json"),
                }
            )
        else:
            typer.echo(
                f"{s.store}: {s.n_cracks} cracks -> {s.n_events} events "
                f"(Mw {s.mw_min:.2f} .. {s.mw_max:.2f}; rules {cfg.cluster}/{cfg.window}); "
                "wrote group 'events'"
            )
