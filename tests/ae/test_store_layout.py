"""Stores of another layout: resuming one is refused (one line, exit 2) before anything is read
or changed.  (Analysing a layout-1 store, with its ``layout_note``: test_known_answers.py.)"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import zarr

from mcsflow.errors import InputFileError
from mcsflow.io import RunStore
from mcsflow.io.layout import SCHEMA_VERSION

ROOT = Path(__file__).resolve().parents[2]


def _store_of_layout(path: Path, version: str) -> None:
    """An unfinished store (no checkpoint yet) whose root says it was written as ``version``."""
    store = RunStore.create(path, config_json=json.dumps({"ae": {}}), seed=0)
    store.set_group_attrs("ae_taps", window_max=5, timestep=1e-7)
    store.close(complete=False)
    zarr.open_group(str(path), mode="r+").attrs["mcsflow_schema_version"] = version


@pytest.mark.parametrize("version", ["1.0", "2.0"])
def test_resume_of_another_layout_is_refused(tmp_path: Path, version: str) -> None:
    path = tmp_path / "old.zarr"
    _store_of_layout(path, version)
    before = sorted(p.relative_to(path).as_posix() for p in path.rglob("*"))
    with pytest.raises(InputFileError, match=f"store layout {version} cannot be resumed"):
        RunStore.open_for_resume(path)
    study = ROOT / "workflows" / "typical_conditions.toml"
    proc = subprocess.run(
        [sys.executable, "-m", "mcsflow.cli", "run", str(study), "--out", str(path), "--resume"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert str(path) in lines[0] and f"layout {version}" in lines[0]
    assert f"(layout {SCHEMA_VERSION})" in lines[0] and "Traceback" not in proc.stderr
    # nothing was trimmed or removed
    assert sorted(p.relative_to(path).as_posix() for p in path.rglob("*")) == before


def test_same_layout_still_resumes(tmp_path: Path) -> None:
    """The check refuses only other layouts: a store of this layout opens for resume."""
    path = tmp_path / "now.zarr"
    _store_of_layout(path, SCHEMA_VERSION)
    RunStore.open_for_resume(path).close(complete=False)
