"""`mcsflow check`: validate a study file and print the resolved values."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from mcsflow.commands._common import cli_errors, print_json


def resolved_summary(study: Any) -> dict[str, Any]:
    """Resolved config (defaults filled) plus derived quantities, as a JSON-ready dict.

    Derived: the composition (eqs 1-6), the scaled box, local damping α (eq 15), and per contact
    class the linear stiffness k_n for equal radii (= E* t, independent of R), k_s = k_n/κ*,
    Poisson's ratio (eq 14), the bond stiffness k̄_n = Ē*/(2R) at R = R_min of the calcite, and the
    sand shear-wave speed (eq 16).
    """
    from mcsflow.composition import composition_from_config
    from mcsflow.materials import (
        CLASS_NAMES,
        bond_kn,
        poisson_from_kratio,
        shear_wave_speed,
        table_from_config,
    )

    comp = composition_from_config(study.composition)
    table = table_from_config(study.materials, study.base_dir)
    geo = study.geometry
    t = geo.thickness
    r_ref = study.calcite.r_min
    classes: dict[str, Any] = {}
    for name in CLASS_NAMES:
        c = table[name]
        kn = c.emod * t
        entry: dict[str, Any] = {
            "emod_Pa": c.emod,
            "kratio": c.kratio,
            "friction": c.friction,
            "kn_equal_radii_N_per_m": kn,
            "ks_equal_radii_N_per_m": kn / c.kratio,
            "poisson_eq14": poisson_from_kratio(c.kratio),
        }
        if name != "wall":
            entry |= {
                "pb_ten_Pa": [c.pb_ten_mean, c.pb_ten_std],
                "pb_coh_Pa": [c.pb_coh_mean, c.pb_coh_std],
                "radius_multiplier": list(c.radius_multiplier),
                "bond_kn_at_r_min_Pa_per_m": float(bond_kn(c.emod, r_ref, r_ref)),
            }
        classes[name] = entry
    sand = table["sand_sand"]
    return {
        "config": study.model_dump(mode="json"),
        "derived": {
            "composition": comp.as_dict(),
            "box_m": [geo.width * geo.scale, geo.height * geo.scale],
            "damping_alpha_eq15": study.engine.alpha,
            "sand_shear_wave_speed_m_per_s_eq16": shear_wave_speed(
                sand.emod, sand.poisson, study.sand.density
            ),
            "contact_classes": classes,
        },
    }


def _flatten(prefix: str, obj: Any, out: list[tuple[str, str]]) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out.append((prefix, f"{obj:.6g}" if isinstance(obj, float) else str(obj)))


def register(app: typer.Typer) -> None:
    """Add the `check` command to the CLI."""

    @app.command("check")
    @cli_errors
    def check(
        config: Path = typer.Argument(..., help="study file (TOML)"),
        scale: float | None = typer.Option(None, "--scale", help="override geometry.scale"),
        as_json: bool = typer.Option(False, "--json", help="print the resolved values as JSON"),
    ) -> None:
        """Validate a study file and print the resolved values and derived quantities."""
        from mcsflow.config import load_study

        study = load_study(config)
        study = study.with_overrides(**{"geometry.scale": scale})
        summary = resolved_summary(study)
        if as_json:
            print_json(summary)
            return
        from rich.console import Console
        from rich.table import Table

        console = Console()
        for title, part in (("resolved config", "config"), ("derived", "derived")):
            rows: list[tuple[str, str]] = []
            _flatten("", summary[part], rows)
            table = Table(title=f"{config}: {title}")
            table.add_column("key")
            table.add_column("value", justify="right")
            for k, v in rows:
                table.add_row(k, v)
            console.print(table)
        typer.echo(f"ok: {config} is valid")
