"""Every command of the CLI is built, and the Dask commands reject bad input in one line."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner


def test_no_command_of_the_cli_is_a_stub() -> None:
    """Every listed command is built: none says "(not built yet)" in the help listing."""
    from mcsflow.cli import app

    r = CliRunner().invoke(app, ["--help"], env={"COLUMNS": "200"})
    assert r.exit_code == 0
    for name in ("ensemble", "calibrate"):
        line = next(ln for ln in r.stdout.splitlines() if f" {name} " in ln)
        assert "not built yet" not in line
    assert "not built yet" not in r.stdout


def test_ensemble_and_calibrate_reject_bad_input_in_one_line(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Bad input: one line naming the option, exit 2, nothing started."""
    from mcsflow.cli import app

    study = tmp_path / "none.toml"
    r = CliRunner().invoke(app, ["ensemble", str(study), "--seeds", "2", "--out", "o"])
    assert r.exit_code == 2 and r.stderr.strip() == f"error: {study}: no such study file"
    good = str(Path(__file__).resolve().parents[2] / "workflows" / "typical_conditions.toml")
    args = ["calibrate", good, "--out", str(tmp_path / "c"), "--target"]
    r = CliRunner().invoke(app, [*args, "peak_stress=abc"])
    assert r.exit_code == 2 and r.stderr.startswith("error: --target peak_stress=abc: expected")
    assert len(r.stderr.strip().splitlines()) == 1
    r = CliRunner().invoke(app, [*args, "modulus=1e9", "--vary", "bonding.gap_ratio=0.1"])
    assert r.exit_code == 2
    assert (
        r.stderr.strip()
        == "error: --vary bonding.gap_ratio=0.1: expected KEY=LOW:HIGH with LOW < HIGH"
    )
    r = CliRunner().invoke(
        app, [*args, "modulus=1e9", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]
    )
    assert r.exit_code == 2
    assert r.stderr.strip() == "error: --workers and --scheduler: give one of them, not both"
    assert not (tmp_path / "c").exists()
