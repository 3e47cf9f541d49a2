"""A reader in this process while a writer appends from another process."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from mcsflow.io import open_group, open_run

FAKE_RUN = Path(__file__).with_name("fake_run.py")
HOLDS = (40, 80, 120)  # checkpoint steps (every 20): everything up to them is committed


def test_reader_sees_growing_committed_prefixes(tmp_path: Path) -> None:
    """The writer waits after its checkpoints at steps 40, 80 and 120 until the reader has
    looked (so the reader sees the store at three known states however slow the machine), and
    the reader also reads as fast as it can while the writer runs in between: every view is an
    exact prefix of the final rows, and at a hold it is exactly the rows up to that step."""
    out = tmp_path / "live.zarr"
    env = {**os.environ, "PYTHONWARNINGS": "error"}
    proc = subprocess.Popen(
        [sys.executable, str(FAKE_RUN), str(out), "--steps", "150", "--checkpoint-every", "20",
         "--hold-at", ",".join(map(str, HOLDS))],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    assert proc.stdin is not None and proc.stdout is not None

    def look() -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        tree = open_run(out)  # raises on any inconsistency; warnings are errors here
        cracks = tree["cracks"].dataset
        taps = open_group(out, "ae_taps")
        return (
            cracks.sizes["crack"],
            cracks.fn.values,
            tree["history"].dataset.step.values,
            taps.fx.values,
        )

    seen: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
    at_hold: dict[int, tuple[int, np.ndarray, np.ndarray, np.ndarray]] = {}
    try:
        assert proc.stdout.readline().strip() == "ready"
        for line in proc.stdout:
            word, _, arg = line.strip().partition(" ")
            if word == "hold":
                at_hold[int(arg)] = look()
                proc.stdin.write("\n")
                proc.stdin.flush()
            elif word == "step" and int(arg) % 25 == 0:
                seen.append(look())  # while the writer goes on
            elif word == "done":
                break
        _rest, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    final = open_run(out)
    crack_steps = final["cracks"].dataset.step.values
    want_fn = final["cracks"].dataset.fn.values
    want_step = final["history"].dataset.step.values
    want_fx = final["ae_taps"].dataset.fx.values
    assert sorted(at_hold) == list(HOLDS)
    for step, (n, _fn, hsteps, fx) in at_hold.items():
        assert n == int(np.sum(crack_steps <= step)), step  # committed up to the checkpoint
        assert hsteps.size == int(np.sum(want_step <= step)), step
        assert fx.size == int(final["cracks"].dataset.tap_count.values[:n].sum()), step
    views = [at_hold[s] for s in HOLDS]
    assert views[0][0] < views[1][0] < views[2][0]  # the reader really saw the store grow
    sizes = [v[0] for v in seen]
    assert len(seen) == 6 and sizes == sorted(sizes)  # monotone growth
    for _, fn, step, fx in seen + views:  # every view is an exact prefix of the final rows
        np.testing.assert_array_equal(fn, want_fn[: fn.size])
        np.testing.assert_array_equal(step, want_step[: step.size])
        np.testing.assert_array_equal(fx, want_fx[: fx.size])
    assert final.attrs["complete"] is True
    assert (
        xr.open_datatree(str(out), engine="zarr")["cracks"].dataset.sizes["crack"] == want_fn.size
    )
