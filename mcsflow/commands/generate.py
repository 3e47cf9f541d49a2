"""`mcsflow generate`: generate a specimen store from a study file."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import typer

from mcsflow.commands._common import cli_errors, print_json


def write_specimen_store(spec: object, out: Path, study_json: str) -> None:
    """Write ``spec`` as the ``specimen`` group of a Zarr v3 store at ``out``.

    Written to ``out`` + ``.partial`` first and renamed at the end, so a failed run never
    leaves a store that looks complete. Root attrs as ``data_schemas/variables/root.toml``
    (``complete`` is set last).
    """
    from datetime import UTC, datetime

    import zarr

    from mcsflow import __version__
    from mcsflow.io.layout import SCHEMA_VERSION
    from mcsflow.io.metadata import git_revision, package_versions

    tmp = out.with_name(out.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    ds = spec.to_dataset()  # type: ignore[attr-defined]
    root = zarr.open_group(str(tmp), mode="w", zarr_format=3)
    root.attrs.update(
        {
            "mcsflow_schema_version": SCHEMA_VERSION,
            "mcsflow_version": __version__,
            "config": study_json,
            "package_versions": package_versions(),
            "git_revision": git_revision(),
            "seed": int(ds.attrs["seed"]),
            "complete": False,
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }
    )
    ds.to_zarr(str(tmp), group="specimen", mode="w", zarr_format=3, consolidated=False)
    root = zarr.open_group(str(tmp), mode="r+", zarr_format=3)
    root.attrs["complete"] = True
    with warnings.catch_warnings():  # "consolidated metadata is not in the v3 spec" notice
        warnings.simplefilter("ignore", UserWarning)
        zarr.consolidate_metadata(str(tmp), zarr_format=3)  # plain xr.open_datatree works
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)


def _echo_err(msg: str) -> None:
    typer.echo(msg, err=True)


def register(app: typer.Typer) -> None:
    """Add the `generate` command to the CLI."""

    @app.command("generate")
    @cli_errors
    def generate(
        config: Path = typer.Argument(..., help="study TOML file"),
        out: Path = typer.Option(..., "--out", "-o", help="output Zarr store (specimen.zarr)"),
        scale: float | None = typer.Option(
            None, "--scale", help="shrink width and height by S, particle sizes kept (0 < S <= 1)"
        ),
        seed: int | None = typer.Option(None, "--seed", help="random seed (default: study's)"),
        as_json: bool = typer.Option(False, "--json", help="print a one-line JSON summary"),
        figures: Path | None = typer.Option(
            None, "--figures", help="also write psd.png (Fig 3) and crystal_stages.png (Fig 2)"
        ),
    ) -> None:
        """Generate a specimen (PSD sand, calcite crystals, packing, bonds) as a Zarr store."""
        from mcsflow.config import load_study
        from mcsflow.errors import ConfigError
        from mcsflow.specimen.build import build_specimen

        study = load_study(config)
        if scale is not None and not 0.0 < scale <= 1.0:
            raise ConfigError(f"--scale: {scale} is outside (0, 1]")
        if seed is not None and seed < 0:
            raise ConfigError(f"--seed: {seed} must be >= 0")
        study = study.with_overrides(**{"geometry.scale": scale, "study.seed": seed})
        spec = build_specimen(study, log=None if as_json else _echo_err)
        write_specimen_store(spec, out, study.to_json())
        if figures is not None:
            from mcsflow.specimen.crystals import CrystalParams
            from mcsflow.specimen.figures import plot_crystal_stages, plot_psd

            figures.mkdir(parents=True, exist_ok=True)
            sand = spec.radius[spec.material == 0]
            plot_psd(spec.psd_size, spec.psd_target, sand, figures / "psd.png")
            c = study.calcite
            params = CrystalParams(
                c.r_min, c.r_max, c.gamma, c.n_vertices, c.n_vertices_std, c.axis_ratio
            )
            plot_crystal_stages(
                params, c.r_min * c.seed_radius_factor, figures / "crystal_stages.png",
                seed=study.study.seed,
            )  # fmt: skip
        summary = spec.summary()
        if as_json:
            print_json(summary)
        else:
            b = summary["bonds"]
            typer.echo(
                f"{out}: {summary['sand_discs']} sand discs, {summary['calcite_seeds']} seeds in "
                f"{summary['crystals']} crystals, porosity {summary['porosity']:.4f}, calcite "
                f"{summary['calcite_fraction']:.4f}, bonds {b['sand_sand']}/"
                f"{b['sand_calcite']}/{b['calcite_calcite']} in {summary['seconds']:.1f} s"
            )
