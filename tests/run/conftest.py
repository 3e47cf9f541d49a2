"""Helpers of the run tests and of the session fixtures built on them (``tests/conftest.py``):
one tiny specimen store and two uninterrupted runs of it.

The specimen is generated once per session (about 720 discs, one numba thread: a few seconds)
and every run uses it through ``--specimen``; the runs go through the real CLI in a subprocess,
as every run of these tests does:

- ``reference_run``: the small study run past its peak to the post-peak stop (strain limit
  raised to 2 %, about 14,000 steps), the one real run whose mechanics the suite checks;
- ``short_reference``: the same specimen stopped at 1 per mille (about 3,300 steps, a
  checkpoint every 1,000 steps, live flush on every sample), the uninterrupted twin of the
  kill -9, Ctrl-C, live-reader and disk-full tests (they compare their stores bit for bit).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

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


POST_PEAK: dict[str, dict[str, object]] = {"loading": {"strain_limit": 0.02}}
"""The reference run's change to the small study: a strain limit beyond the post-peak stop."""

SHORT: dict[str, dict[str, object]] = {
    "loading": {"strain_limit": 0.001, "monitoring_strains": [0.0004, 0.0008]},
    "output": {"checkpoint_every": 1000, "live_flush_seconds": 0.0},
}
"""The short runs' changes: stop at 1 per mille (snapshots at 0.4 and 0.8 per mille);
checkpoints at steps 1000 (after the relaxation), 2000 and 3000; every history sample committed
at once (only when rows become visible changes, never the rows)."""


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


@dataclass(frozen=True)
class Reference:
    """An uninterrupted run of a small-study variant: its config, store and ``--json`` summary."""

    config: Path
    store: Path
    summary: dict[str, object]
    stdout: str
    stderr: str


def _reference(
    tmp: Path, specimen: Path, name: str, sections: dict[str, dict[str, object]]
) -> Reference:
    cfg = study_variant(tmp, name, **sections)
    out = tmp / f"{name}.zarr"
    proc = run_cli("run", cfg, "--out", out, "--specimen", specimen, "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    return Reference(cfg, out, summary, proc.stdout, proc.stderr)
