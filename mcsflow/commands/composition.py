"""`mcsflow composition`: the model composition from lab porosity and pore filling (eqs 1-6)."""

from __future__ import annotations

import typer

from mcsflow.commands._common import cli_errors, print_json


def register(app: typer.Typer) -> None:
    """Add the `composition` command to the CLI."""

    @app.command("composition")
    @cli_errors
    def composition(
        n_lab: float = typer.Option(0.405, "--n-lab", help="laboratory porosity (0, 1)"),
        pore_filling: float | None = typer.Option(
            None, "--pore-filling", help="pore filling P (0, 1) (eq 1); default 0.182"
        ),
        masses: str | None = typer.Option(
            None,
            "--masses",
            help="comma-separated CaCO3 mass per cementation cycle [kg] (eq 2), "
            "instead of --pore-filling",
        ),
        pore_volume: float | None = typer.Option(
            None, "--pore-volume", help="pore volume of the lab specimen [m^3] (with --masses)"
        ),
        calcite_density: float = typer.Option(
            2710.0, "--calcite-density", help="CaCO3 density [kg/m^3]"
        ),
        as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
    ) -> None:
        """Area fractions of the 2-D model from lab porosity and pore filling (eqs 1-6)."""
        from mcsflow.composition import compose, pore_filling_from_masses
        from mcsflow.errors import ConfigError

        if masses is not None:
            if pore_filling is not None:
                raise ConfigError("--masses and --pore-filling: give one of them, not both")
            if pore_volume is None:
                raise ConfigError("--masses: needs --pore-volume")
            try:
                values = [float(m) for m in masses.split(",") if m.strip()]
            except ValueError:
                msg = f"--masses: not a comma-separated list of numbers: {masses!r}"
                raise ConfigError(msg) from None
            p = pore_filling_from_masses(values, calcite_density, pore_volume)
        else:
            p = 0.182 if pore_filling is None else pore_filling
        comp = compose(n_lab, p)
        if as_json:
            print_json(
                {
                    "n_2d": comp.n_2d,
                    "calcite_fraction": comp.calcite_fraction,
                    "sand_fraction": comp.sand_fraction,
                    "n_sand": comp.n_sand,
                }
            )
            return
        from rich.console import Console
        from rich.table import Table

        table = Table(title="Model composition (paper eqs 1-6)")
        table.add_column("quantity")
        table.add_column("eq", justify="center")
        table.add_column("value", justify="right")
        rows = [
            ("lab porosity n_lab", "", comp.n_lab),
            ("pore filling P = V_CaCO3 / V_pore", "1-2", comp.pore_filling),
            ("2-D porosity n_2d = 0.42 n² + 0.25 n", "3", comp.n_2d),
            ("calcite area fraction P · n_2d", "4", comp.calcite_fraction),
            ("sand area fraction 1 − CaCO3", "5", comp.sand_fraction),
            ("porosity after filling n_2d (1 − P)", "6", comp.n_sand),
        ]
        for name, eq, value in rows:
            table.add_row(name, eq, f"{value:.4f}")
        Console().print(table)
