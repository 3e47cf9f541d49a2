"""The `mcsflow` command line: composition, check, version, stubs, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from mcsflow import __version__
from mcsflow.cli import app

runner = CliRunner()


def test_version() -> None:
    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0
    assert __version__ in r.output


def test_composition_json_matches_paper() -> None:
    r = runner.invoke(app, ["composition", "--n-lab", "0.405", "--pore-filling", "0.182", "--json"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert set(got) == {"n_2d", "calcite_fraction", "sand_fraction", "n_sand"}
    for key, want in (
        ("n_2d", 0.1701),
        ("calcite_fraction", 0.0310),
        ("sand_fraction", 0.9690),
        ("n_sand", 0.1392),
    ):
        assert got[key] == pytest.approx(want, abs=5e-5), key


def test_composition_table() -> None:
    r = runner.invoke(app, ["composition"])
    assert r.exit_code == 0
    assert "0.1701" in r.stdout
    assert "0.1392" in r.stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["composition", "--n-lab", "1.3"], "composition.n_lab"),
        (["composition", "--pore-filling", "-0.1"], "composition.pore_filling"),
        (["composition", "--masses", "a,b", "--pore-volume", "1e-5"], "--masses"),
        (["composition", "--masses", "0.01"], "--pore-volume"),
    ],
)
def test_bad_cli_values_exit_2(args: list[str], needle: str) -> None:
    r = runner.invoke(app, args)
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    assert needle in lines[0]
    assert "Traceback" not in r.output


def test_check_prints_resolved_values(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text("[composition]\npore_filling = 0.2\n")
    r = runner.invoke(app, ["check", str(p), "--json"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert got["config"]["composition"]["pore_filling"] == 0.2
    assert got["config"]["loading"]["platen_speed"] == 0.05  # default filled in
    comp = got["derived"]["composition"]
    assert comp["calcite_fraction"] == pytest.approx(0.2 * comp["n_2d"])
    ss = got["derived"]["contact_classes"]["sand_sand"]
    assert ss["kn_equal_radii_N_per_m"] == pytest.approx(1.5e9)
    assert ss["ks_equal_radii_N_per_m"] == pytest.approx(1.5e9 / 1.2)
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 0
    assert "is valid" in r.stdout


def test_check_bad_config_one_line(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text("[calcite]\nr_min = 1e-3\nr_max = 5e-4\n")
    r = runner.invoke(app, ["check", str(p)])
    assert r.exit_code == 2
    assert r.stderr.count("\n") == 1
    assert "calcite: r_min" in r.stderr
    r = runner.invoke(app, ["check", str(tmp_path / "none.toml")])
    assert r.exit_code == 2
    assert "no such study file" in r.stderr


def test_console_script_exit_code(tmp_path: Path) -> None:
    """The installed entry point (not only CliRunner) exits 2 without a traceback."""
    p = tmp_path / "s.toml"
    p.write_text("[geometry]\nheight = 0\n")
    r = subprocess.run(
        [sys.executable, "-m", "mcsflow.cli", "check", str(p)], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert "geometry.height" in r.stderr
    assert "Traceback" not in r.stderr
