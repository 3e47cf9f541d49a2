"""`mcsflow report`: figures, Table 3 parameters and the `analysis` group of a finished run."""

from __future__ import annotations

from pathlib import Path

import typer

from mcsflow.commands._common import cli_errors, print_json


def register(app: typer.Typer) -> None:
    """Add the `report` command to the CLI."""

    # registered as every command is; `analyse` takes the same store argument
    @app.command("report", help="Figures and Table 3 parameters of a finished run store.")
    @cli_errors
    def report(
        store: Path = typer.Argument(..., help="finished run store (a .zarr folder)"),
        out: Path | None = typer.Option(
            None, "--out", help="report folder (default: <run>.report next to the store)"
        ),
        as_json: bool = typer.Option(False, "--json", help="last line: the summary as JSON"),
        vtk: bool = typer.Option(
            False, "--vtk", help="also write ParaView files (.vtp per snapshot + .pvd)"
        ),
        bin_width: float = typer.Option(0.2, "--bin-width", min=1e-3, help="Mw bin width"),
        map_cells: int = typer.Option(
            50, "--map-cells", min=2, help="cloud-map cells across the width"
        ),
        map_method: str = typer.Option(
            "linear", "--map-method", help="cloud-map interpolation: linear, nearest, max"
        ),
        no_store: bool = typer.Option(
            False, "--no-store", help="do not write the analysis group into the run store"
        ),
    ) -> None:
        """Analyse a finished run store: PNG figures, summary.json, report.md, `analysis` group."""
        from mcsflow.analysis import analyse_store, write_analysis
        from mcsflow.errors import ConfigError
        from mcsflow.plotting.report import write_report

        if map_method not in ("linear", "nearest", "max"):
            raise ConfigError(f"--map-method: {map_method!r} is not linear, nearest or max")
        res = analyse_store(
            store,
            bin_width=bin_width,
            map_nx=map_cells,
            map_method=map_method,  # type: ignore[arg-type]
        )
        out_dir = out if out is not None else store.with_name(store.name + ".report")
        for note in res.notes:
            if note.startswith(("no events", "events group")):
                typer.echo(f"note: {note}", err=True)
        summary = write_report(res, out_dir, run_info=_run_info(store, res.history))
        if not no_store:
            write_analysis(res)
            summary["analysis_group"] = True
        if vtk:
            from mcsflow.plotting.vtk import have_pyvista, write_pvd

            if have_pyvista():
                snaps = {name: _snapshot(store, name) for name in _snapshot_names(store)}
                pvd = write_pvd(snaps, out_dir / "vtk")
                summary["vtk"] = str(pvd)
            else:
                typer.echo("note: --vtk needs the optional extra pyvista; skipped", err=True)
                summary["vtk"] = None
        if as_json:
            print_json(summary)
        else:
            typer.echo(_paragraph(summary))


def _run_info(store: Path, history) -> dict[str, str]:  # type: ignore[no-untyped-def]
    """Rows heading ``report.md``: what was run, from the store's root attrs and history."""
    import json

    from mcsflow.io import open_run

    attrs = open_run(store).attrs
    info = {"run store": f"`{store}`"}
    try:
        cfg = json.loads(str(attrs.get("config", "{}")))
    except ValueError:
        cfg = {}
    study = cfg.get("study", {})
    geometry = cfg.get("geometry", {})
    if study.get("name"):
        info["study"] = str(study["name"])
    if "scale" in geometry:
        w, h = geometry.get("width", 0.0), geometry.get("height", 0.0)
        sc = float(geometry["scale"])
        info["scale"] = f"{sc:g} ({w * sc * 1e3:g} mm × {h * sc * 1e3:g} mm)"
    info["seed"] = str(attrs.get("seed", "?"))
    path = int(study.get("perturbation", 0) or 0)
    if path:
        size = float(study.get("perturbation_size", 0.0))
        info["loading path"] = f"{path} (one bonded sand disc moved {size:g} m before the run)"
    if history.sizes.get("sample", 0):
        info["steps"] = str(int(history["step"].values[-1]))
    info["written by"] = (
        f"mcsflow {attrs.get('mcsflow_version', '?')} (git {attrs.get('git_revision', '?')}), "
        f"run created {attrs.get('created_utc', '?')}"
    )
    return info


def _snapshot_names(store: Path) -> list[str]:
    from mcsflow.io import list_groups

    return [g.split("/", 1)[1] for g in list_groups(store) if g.startswith("snapshots/")]


def _snapshot(store: Path, name: str):  # type: ignore[no-untyped-def]
    from mcsflow.io import open_group

    return open_group(store, f"snapshots/{name}").load()


def _fmt(v: object, scale: float, unit: str, digits: int = 3) -> str:
    if not isinstance(v, int | float):
        return "n/a"
    return f"{v * scale:.{digits}g} {unit}".rstrip()


def _paragraph(s: dict) -> str:  # type: ignore[type-arg]
    t = s["table3"]
    g = s["crack_growth"]
    lines = [
        f"{s['store']}: sigma_p {_fmt(t['peak_stress'], 1e-6, 'MPa')} (paper 4.80), "
        f"eps_p {_fmt(t['peak_strain'], 1e3, 'permille')} (3.4), "
        f"E secant@50% {_fmt(t['modulus_secant'], 1e-9, 'GPa')} (1.42); "
        f"cracks {s['cracks']['tensile']} tensile + {s['cracks']['shear']} shear",
        f"eq 22: a {_fmt(g['a'], 1, '')}, B {_fmt(g['B'], 1, '')}, d {_fmt(g['d'], 1, 'steps')}, "
        f"R2 {_fmt(g['r2'], 1, '')} [{g['status']}]",
    ]
    if "mw" in s:
        m = s["mw"]
        lines.append(
            f"Mw: {m['n']} events, {_fmt(m['mw_min'], 1, '')} .. {_fmt(m['mw_max'], 1, '')}, "
            f"Gaussian mu {_fmt(m['mu'], 1, '')} sigma {_fmt(m['sigma'], 1, '')} "
            f"R2 {_fmt(m['r2'], 1, '')}, most likely [{m['mode_low']}, {m['mode_high']})"
        )
    n_figures = len(s["figures"])
    lines.append(f"report: {s['report_dir']} ({n_figures} figures, summary.json, report.md)")
    return "\n".join(lines)
