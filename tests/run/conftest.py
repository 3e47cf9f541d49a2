"""Session fixtures of the run tests: one tiny specimen store and one uninterrupted reference run.

The specimen is generated once per session (about 720 discs, one numba thread: a few seconds)
and every run uses it through ``--specimen``; the reference run goes through the real CLI in a
subprocess, as every run of these tests does.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numba
import pytest

HERE = Path(__file__).parent
SMALL_STUDY = HERE / "small_study.toml"


def cli_env() -> dict[str, str]:
    """Environment of a CLI subprocess (no colour, plain progress)."""
    env = dict(os.environ)
    env.update({"NO_COLOR": "1", "TERM": "dumb", "COLUMNS": "120"})
    return env


def mcsflow_cmd(*args: str | Path) -> list[str]:
    """``python -m mcsflow.cli ARGS`` with this interpreter."""
    return [sys.executable, "-m", "mcsflow.cli", *map(str, args)]


def run_cli(*args: str | Path, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    """Run ``mcsflow ARGS`` to its end; returns the completed process (text output)."""
    return subprocess.run(
        mcsflow_cmd(*args), capture_output=True, text=True, env=cli_env(), timeout=timeout
    )


def study_variant(tmp: Path, name: str, **sections: dict[str, object]) -> Path:
    """A copy of the small study with keys added to its sections (``engine={"timestep": 1}``)."""
    lines = SMALL_STUDY.read_text(encoding="utf-8").splitlines()
    out: list[str] = []
    current = ""
    for line in lines:
        head = line.strip()
        if head.startswith("["):
            current = head.strip("[]")
            out.append(line)
            for key, value in sections.get(current, {}).items():
                out.append(f"{key} = {json.dumps(value)}")
            continue
        key = head.split("=", 1)[0].strip()
        if "=" in head and key in sections.get(current, {}):
            continue  # replaced above
        out.append(line)
    path = tmp / f"{name}.toml"
    path.write_text("\n".join(out) + "\n", encoding="utf-8")
    return path


def assert_same_store(a: Path, b: Path) -> None:
    """Every group of two run stores holds the same rows, bit for bit (snapshots included)."""
    import numpy as np

    from mcsflow.io import list_groups, open_group

    groups = list_groups(a)
    assert groups == list_groups(b)
    assert {"specimen", "history", "cracks", "ae_taps"} <= set(groups)
    for name in groups:
        da, db = open_group(a, name).load(), open_group(b, name).load()
        assert list(da.data_vars) == list(db.data_vars), name
        assert dict(da.sizes) == dict(db.sizes), name
        for var in da.data_vars:
            x, y = da[var].values, db[var].values
            assert x.dtype == y.dtype and x.shape == y.shape, f"{name}.{var}"
            xb, yb = x.reshape(-1).view(np.uint8), y.reshape(-1).view(np.uint8)
            assert np.array_equal(xb, yb), f"{name}.{var} differs"
        if name.startswith("snapshots/"):
            for key in ("step", "time", "strain", "stress"):
                assert da.attrs[key] == db.attrs[key], f"{name}.{key}"


@pytest.fixture(scope="session")
def specimen_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A specimen store of the small study (generated in-process with one numba thread)."""
    from mcsflow.commands.generate import write_specimen_store
    from mcsflow.config import load_study
    from mcsflow.specimen.build import build_specimen

    study = load_study(SMALL_STUDY)
    out = tmp_path_factory.mktemp("specimen") / "specimen.zarr"
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        spec = build_specimen(study)
    finally:
        numba.set_num_threads(old)
    write_specimen_store(spec, out, study.to_json())
    return out


@dataclass(frozen=True)
class Reference:
    """An uninterrupted run of the small study: its store and its ``--json`` summary."""

    store: Path
    summary: dict[str, object]
    stdout: str
    stderr: str


@pytest.fixture(scope="session")
def reference_run(tmp_path_factory: pytest.TempPathFactory, specimen_store: Path) -> Reference:
    """The small study run to its stop rule through the CLI (``--json``)."""
    out = tmp_path_factory.mktemp("reference") / "run.zarr"
    proc = run_cli("run", SMALL_STUDY, "--out", out, "--specimen", specimen_store, "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    return Reference(out, summary, proc.stdout, proc.stderr)
