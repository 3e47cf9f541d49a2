"""Fixtures of the ensemble and calibration tests: a tiny study and one 3-member ensemble.

The tiny study is the run tests' small specimen (scale 0.06, about 720 discs, one numba
thread) with another strain limit: 6 per mille (default) lets every member pass its peak (3.9 to
5.4 per mille for seeds 20260101-03); the session's ensemble stops at 2 per mille (it tests the
machinery, not the peak) and runs once through the real CLI on a 2-worker LocalCluster.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.run.conftest import SMALL_STUDY, cli_env

SEEDS = 3
FIRST_SEED = 20260101


def tiny_study(folder: Path, strain_limit: float = 0.006) -> Path:
    """The small study with ``loading.strain_limit`` replaced, written into ``folder``."""
    text = SMALL_STUDY.read_text(encoding="utf-8")
    assert "strain_limit = 0.004" in text
    path = folder / "tiny.toml"
    line = f"strain_limit = {strain_limit}"
    if strain_limit <= 3.6e-3:  # below points A-E and stop_min_strain: both at half
        line += f"\nmonitoring_strains = [{strain_limit / 2}]\nstop_min_strain = {strain_limit / 2}"
    path.write_text(text.replace("strain_limit = 0.004", line))
    return path


def mcsflow(*args: str | Path, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    """Run the CLI in a subprocess (as a user would), text output."""
    cmd = [sys.executable, "-m", "mcsflow.cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, env=cli_env(), timeout=timeout)


@dataclass(frozen=True)
class Ensemble:
    """The session's ensemble: its study file, folder and ``--json`` line."""

    study: Path
    out: Path
    summary: dict[str, object]
    stderr: str


@pytest.fixture(scope="session")
def ensemble_run(tmp_path_factory: pytest.TempPathFactory) -> Ensemble:
    """3 members of the tiny study on a 2-worker cluster, through ``mcsflow ensemble``."""
    folder = tmp_path_factory.mktemp("ensemble")
    study = tiny_study(folder, strain_limit=0.002)  # the machinery, not the peak: short runs
    out = folder / "ens"
    proc = mcsflow(
        "ensemble", study, "--seeds", SEEDS, "--out", out, "--workers", 2, "--threads", 1,
        "--json",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return Ensemble(study, out, json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr)
