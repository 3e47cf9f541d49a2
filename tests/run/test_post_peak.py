"""The small specimen run past its peak to the post-peak stop rule (slow: about twice the steps
of the default-suite run)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mcsflow.io import open_group, validate_store
from tests.run.conftest import run_cli, study_variant


@pytest.mark.slow
def test_post_peak_stop(tmp_path: Path, specimen_store: Path) -> None:
    cfg = study_variant(tmp_path, "post_peak", loading={"strain_limit": 0.02})
    out = tmp_path / "post_peak.zarr"
    proc = run_cli("run", cfg, "--out", out, "--specimen", specimen_store, "--json")
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout.strip().splitlines()[-1])
    assert s["stopped_by"] == "post_peak"
    h = open_group(out, "history").load()
    stress = h["stress"].values
    k = int(np.argmax(stress))
    assert k < stress.size - 1 and stress[-1] < 0.7 * stress[k] <= stress[-2]
    assert validate_store(out) == []
