"""A reader in this process while a writer appends from another process."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

from mcsflow.io import open_group, open_run

FAKE_RUN = Path(__file__).with_name("fake_run.py")


def test_reader_sees_growing_committed_prefixes(tmp_path: Path) -> None:
    out = tmp_path / "live.zarr"
    env = {**os.environ, "PYTHONWARNINGS": "error"}
    proc = subprocess.Popen(
        [
            sys.executable,
            str(FAKE_RUN),
            str(out),
            "--steps",
            "150",
            "--checkpoint-every",
            "20",
            "--sleep",
            "0.004",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "ready"
    seen: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        tree = open_run(out)  # raises on any inconsistency; warnings are errors here
        cracks = tree["cracks"].dataset
        taps = open_group(out, "ae_taps")
        seen.append(
            (
                cracks.sizes["crack"],
                cracks.fn.values,
                tree["history"].dataset.step.values,
                taps.fx.values,
            )
        )
    _rest, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    final = open_run(out)
    want_fn = final["cracks"].dataset.fn.values
    want_step = final["history"].dataset.step.values
    want_fx = final["ae_taps"].dataset.fx.values
    sizes = [s[0] for s in seen]
    assert len(seen) >= 5 and sizes == sorted(sizes)  # monotone growth
    assert len(set(sizes)) >= 3  # the reader really saw the store grow
    for _, fn, step, fx in seen:  # every view is an exact prefix of the final rows
        np.testing.assert_array_equal(fn, want_fn[: fn.size])
        np.testing.assert_array_equal(step, want_step[: step.size])
        np.testing.assert_array_equal(fx, want_fx[: fx.size])
    assert final.attrs["complete"] is True
    assert (
        xr.open_datatree(str(out), engine="zarr")["cracks"].dataset.sizes["crack"] == want_fn.size
    )
