"""`mcsflow run --resume` on a path without a run store (a member killed during genesis)
starts the run and says so; a path holding something else is still refused (one line)."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from mcsflow.cli import app
from mcsflow.io.readers import root_attrs
from tests.calibrate.conftest import tiny_study


@pytest.mark.parametrize("leftover", ["missing", "empty folder"])
def test_resume_without_a_store_starts_the_run(
    tmp_path: Path, specimen_store: Path, leftover: str
) -> None:
    study = tiny_study(tmp_path, strain_limit=0.0004)  # a short run: the path, not the physics
    out = tmp_path / "run.zarr"
    if leftover == "empty folder":
        out.mkdir()
    args = ["run", str(study), "--out", str(out), "--specimen", str(specimen_store), "--resume"]
    r = CliRunner().invoke(app, [*args, "--json"])
    assert r.exit_code == 0, r.output
    assert f"{out}: no run store yet; starting the run" in r.stderr
    assert root_attrs(out)["complete"] is True


def test_resume_on_a_foreign_folder_is_refused(tmp_path: Path) -> None:
    study = tiny_study(tmp_path)
    out = tmp_path / "run.zarr"
    out.mkdir()
    (out / "notes.txt").write_text("not a store")
    r = CliRunner().invoke(app, ["run", str(study), "--out", str(out), "--resume"])
    assert r.exit_code == 2
    assert r.stderr == f"error: {out}: no run store to resume\n"  # one line, the folder named
    assert (out / "notes.txt").read_text() == "not a store"  # and left as it was
