"""`mcsflow run` end to end through the real CLI (subprocesses): stop rule, store validity,
kill -9 and Ctrl-C with bit-identical resume, live reading, refusals before any store exists."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr

from mcsflow.io import committed_rows, open_group, open_run, validate_store
from tests.run.conftest import (
    SMALL_STUDY,
    Reference,
    assert_same_store,
    cli_env,
    mcsflow_cmd,
    run_cli,
    study_variant,
)

SUMMARY_KEYS = [
    "peak_stress_Pa",
    "peak_strain",
    "cracks",
    "cracks_tensile",
    "cracks_shear",
    "steps",
    "seconds",
    "stopped_by",
]


def _checkpoint_step(store: Path) -> int | None:
    """Step of the store's current checkpoint (None while there is none)."""
    try:
        ck = zarr.open_group(str(store), path="_checkpoint", mode="r", use_consolidated=False)
        cur = ck.attrs.get("current")
        if not cur:
            return None
        return int(zarr.open_group(str(store), path=f"_checkpoint/{cur}", mode="r").attrs["step"])
    except (FileNotFoundError, KeyError, ValueError, OSError):
        return None


def _wait_for(proc: subprocess.Popen[str], cond, timeout: float = 300.0) -> None:  # type: ignore[no-untyped-def]
    t0 = time.monotonic()
    while not cond():
        assert proc.poll() is None, f"run ended before the condition: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout, "timed out waiting for the run"
        time.sleep(0.05)


def test_run_reaches_stop_rule_and_validates(reference_run: Reference) -> None:
    ref = reference_run
    s = ref.summary
    assert list(s) == SUMMARY_KEYS
    assert s["stopped_by"] in ("post_peak", "strain_limit")
    assert validate_store(ref.store) == []
    tree = xr.open_datatree(ref.store, engine="zarr", chunks={})
    assert {"specimen", "history", "cracks", "ae_taps", "snapshots"} <= set(tree.children)
    assert tree.attrs["complete"] is True
    assert json.loads(tree.attrs["config"])["geometry"]["scale"] == 0.06
    assert set(tree["snapshots"].children) == {"A", "B", "C", "D", "E", "peak", "final"}
    h = open_group(ref.store, "history").load()
    stress, strain = h["stress"].values, h["strain"].values
    k = int(np.argmax(stress))
    assert s["peak_stress_Pa"] == stress[k] and s["peak_strain"] == strain[k]
    assert h["step"].values[-1] == s["steps"]
    if s["stopped_by"] == "post_peak":  # the first sample under 0.7 peak after the peak ends it
        assert stress[-1] < 0.7 * stress[k] and np.all(stress[k:-1] >= 0.7 * stress[k])
    assert np.all(np.diff(h["step"].values) > 0) and np.all(np.diff(strain) > 0)
    cracks = open_group(ref.store, "cracks").load()
    assert cracks.sizes["crack"] == s["cracks"] > 0
    assert int(np.sum(cracks["mode"].values == 1)) == s["cracks_tensile"]
    assert h["cracks_tensile"].values[-1] + h["cracks_shear"].values[-1] == s["cracks"]
    start, count = cracks["tap_start"].values, cracks["tap_count"].values
    assert np.array_equal(start[1:], (start + count)[:-1])
    taps = open_group(ref.store, "ae_taps").load()
    assert taps.sizes["tap"] == int(start[-1] + count[-1])
    assert np.array_equal(taps["crack"].values, np.repeat(np.arange(start.size), count))
    peak = tree["snapshots/peak"]
    assert peak.attrs["step"] == h["step"].values[k]
    for label, e in zip("ABCDE", (1.0e-3, 2.0e-3, 3.0e-3, 3.4e-3, 3.6e-3), strict=True):
        snap = tree[f"snapshots/{label}"].attrs
        j = int(np.searchsorted(h["step"].values, snap["step"]))
        assert snap["strain"] >= e and (j == 0 or strain[j - 1] < e)  # first sample past it
    assert "Peak stress" not in ref.stdout  # --json: the summary line only


def test_kill9_then_resume_gives_the_same_rows(
    tmp_path: Path, specimen_store: Path, reference_run: Reference
) -> None:
    out = tmp_path / "killed.zarr"
    args = ("run", SMALL_STUDY, "--out", out, "--specimen", specimen_store, "--json")
    proc = subprocess.Popen(
        mcsflow_cmd(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=cli_env(),
    )  # fmt: skip
    try:
        first: list[int] = []

        def past_second_checkpoint() -> bool:
            step = _checkpoint_step(out)
            if step is not None and not first:
                first.append(step)
            return bool(first) and step is not None and step > first[0]

        _wait_for(proc, past_second_checkpoint)
        time.sleep(0.3)  # rows after the checkpoint get written, then the process dies
        proc.kill()
    finally:
        proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    assert zarr.open_group(str(out), mode="r").attrs["complete"] is False
    resumed = run_cli("run", SMALL_STUDY, "--out", out, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads(resumed.stdout.strip().splitlines()[-1])
    ref = {k: v for k, v in reference_run.summary.items() if k != "seconds"}
    assert {k: v for k, v in summary.items() if k != "seconds"} == ref
    assert validate_store(out) == []
    assert_same_store(out, reference_run.store)


def test_sigint_checkpoints_exits_130_and_resumes(
    tmp_path: Path, specimen_store: Path, reference_run: Reference
) -> None:
    out = tmp_path / "interrupted.zarr"
    args = ("run", SMALL_STUDY, "--out", out, "--specimen", specimen_store)
    proc = subprocess.Popen(
        mcsflow_cmd(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=cli_env(),
    )  # fmt: skip
    try:
        _wait_for(proc, lambda: _checkpoint_step(out) is not None)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("interrupted at step ") and "--resume" in last
    step = int(last.split()[3].rstrip(":"))
    assert _checkpoint_step(out) == step  # the checkpoint is at the step it stopped
    assert committed_rows(out, "history") == open_group(out, "history").sizes["sample"]
    assert open_group(out, "history")["step"].values[-1] == step
    resumed = run_cli("run", SMALL_STUDY, "--out", out, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr
    assert_same_store(out, reference_run.store)


def test_live_reader_sees_rows_while_the_run_writes(
    tmp_path: Path, specimen_store: Path, reference_run: Reference
) -> None:
    cfg = study_variant(tmp_path, "live", output={"live_flush_seconds": 0.0})
    out = tmp_path / "live.zarr"
    args = ("run", cfg, "--out", out, "--specimen", specimen_store, "--json")
    proc = subprocess.Popen(
        mcsflow_cmd(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=cli_env(),
    )  # fmt: skip
    seen: list[int] = []
    try:
        _wait_for(proc, lambda: _checkpoint_step(out) is not None)
        while proc.poll() is None and len(set(seen)) < 4:
            tree = open_run(out)  # from another process, while it writes
            n = tree["history"].sizes["sample"]
            steps = tree["history"]["step"].values
            assert steps.shape == (n,) and np.all(np.diff(steps) > 0)
            seen.append(n)
            time.sleep(0.2)
        proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    assert len(set(seen)) >= 3, f"history did not grow visibly while running: {seen}"
    assert seen == sorted(seen)
    final = open_group(out, "history")
    assert final.sizes == open_group(reference_run.store, "history").sizes
    assert validate_store(out) == []


def test_existing_out_is_an_error(tmp_path: Path, specimen_store: Path) -> None:
    out = tmp_path / "exists.zarr"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    proc = run_cli("run", SMALL_STUDY, "--out", out, "--specimen", specimen_store)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "exists" in lines[0] and "--resume" in lines[0]
    assert (out / "keep.txt").read_text() == "mine"


@pytest.mark.parametrize(
    ("section", "key", "value", "needle"),
    [
        ("engine", "timestep", 1.0e-5, "engine.timestep"),
        ("output", "ae_window_max", 2, "output.ae_window_max"),
    ],
)
def test_bad_config_refused_before_any_store(
    tmp_path: Path, specimen_store: Path, section: str, key: str, value: object, needle: str
) -> None:
    cfg = study_variant(tmp_path, key, **{section: {key: value}})
    out = tmp_path / "never.zarr"
    proc = run_cli("run", cfg, "--out", out, "--specimen", specimen_store)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith(f"error: {needle}") and "Traceback" not in proc.stderr
    assert not out.exists()
