"""Checkpoints: bit-for-bit state, atomic switch, trim-to-marks on resume, kill -9 + resume."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr
from iohelpers import CONFIG_JSON, rows

from mcsflow.errors import InputFileError
from mcsflow.io import RunStore, list_groups, open_run, validate_store
from mcsflow.io import checkpoint as ckpt

FAKE_RUN = Path(__file__).with_name("fake_run.py")


def test_checkpoint_roundtrip_is_bitwise(store: RunStore, rng: np.random.Generator) -> None:
    state = {
        "x": rng.normal(size=1000),
        "special": np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324]),
        "ids": rng.integers(-(2**62), 2**62, size=(50, 3)),
        "flags": rng.integers(0, 2, size=7).astype(bool),
        "small": rng.integers(0, 9, size=4).astype(np.int8),
        "empty": np.zeros(0, dtype=np.float64),
        "scalar": np.array(3.5),
    }
    store.cracks.append(rows("cracks", 0, 20))
    marks = store.checkpoint(42, state, {"peak_stress": 1.5e6, "stopped": None})
    assert marks == {"history": 0, "cracks": 20, "ae_taps": 0, "ae_body_taps": 0}
    ck = store.load_checkpoint()
    assert ck is not None and ck.step == 42 and ck.marks == marks
    assert ck.extra == {"peak_stress": 1.5e6, "stopped": None}
    assert set(ck.state) == set(state)
    for key, arr in state.items():
        got = ck.state[key]
        assert got.dtype == arr.dtype and got.shape == arr.shape, key
        assert got.tobytes() == arr.tobytes(), key


def test_failed_checkpoint_keeps_previous(store: RunStore, monkeypatch: pytest.MonkeyPatch) -> None:
    store.checkpoint(10, {"a": np.arange(3.0), "b": np.arange(4)}, {"n": 1})

    def broken(*args: object, **kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(zarr.Array, "__setitem__", broken)  # dies after creating the group
    with pytest.raises(Exception, match="No space left"):
        store.checkpoint(20, {"a": np.arange(3.0) + 1, "b": np.arange(4)}, {"n": 2})
    monkeypatch.undo()
    ck = store.load_checkpoint()
    assert ck is not None and ck.step == 10 and ck.extra == {"n": 1}
    np.testing.assert_array_equal(ck.state["a"], np.arange(3.0))
    RunStore.open_for_resume(store.path)  # removes the half-written checkpoint
    assert [k for k, _ in zarr.open_group(str(store.path / "_checkpoint")).groups()] == [
        zarr.open_group(str(store.path / "_checkpoint")).attrs["current"]
    ]


def test_resume_trims_to_marks_and_drops_later_snapshots(store: RunStore) -> None:
    disc = {k: np.zeros(3) for k in ("x", "y", "r", "rotation", "vx", "vy", "omega")}
    disc["clump"] = np.full(3, -1, dtype=np.int64)
    con = {k: np.zeros(2) for k in ("fx", "fy", "cx", "cy")}
    con |= {"i": np.zeros(2, np.int64), "j": np.ones(2, np.int64), "bonded": np.ones(2, np.int8)}
    kw = {"discs": disc, "contacts": con, "time": 0.0, "strain": 1e-3, "stress": 1e5}
    store.write_snapshot("A", step=5, **kw)
    store.cracks.append(rows("cracks", 0, 20))
    store.history.append(rows("history", 0, 3))
    store.checkpoint(10, {"x": np.arange(2.0)})
    store.cracks.append(rows("cracks", 20, 40))  # flushed whole chunks after the checkpoint
    store.write_snapshot("B", step=15, **kw)
    assert store.cracks.committed_rows == 48  # 20 + 12 completes chunk 1, then chunk 2
    path = store.path
    resumed = RunStore.open_for_resume(path)  # as after kill -9: nothing closed
    assert resumed.cracks.committed_rows == 20 and resumed.history.committed_rows == 3
    assert resumed.snapshot_points() == ["A"]
    tree = open_run(path)
    assert tree["cracks"].dataset.sizes["crack"] == 20
    assert zarr.open_array(str(path / "cracks" / "fn"), mode="r").shape == (20,)
    resumed.cracks.append(rows("cracks", 20, 40))
    resumed.close(complete=True)
    ds = open_run(path)["cracks"].dataset
    np.testing.assert_array_equal(ds.fn.values, rows("cracks", 0, 60)["fn"])
    assert not (path / "_checkpoint").exists()
    assert validate_store(path) == []
    with pytest.raises(InputFileError, match="complete"):
        RunStore.open_for_resume(path)


def test_resume_without_checkpoint_starts_over(store: RunStore) -> None:
    store.cracks.append(rows("cracks", 0, 40))
    resumed = RunStore.open_for_resume(store.path)
    assert resumed.load_checkpoint() is None
    assert resumed.cracks.committed_rows == 0 and resumed.cracks.total_rows == 0


def test_create_refuses_existing(tmp_path: Path) -> None:
    p = tmp_path / "r.zarr"
    RunStore.create(p, config_json=CONFIG_JSON, seed=1)
    with pytest.raises(InputFileError, match="exists; use --resume"):
        RunStore.create(p, config_json=CONFIG_JSON, seed=1)
    RunStore.create(p, config_json=CONFIG_JSON, seed=2, overwrite=True)
    assert open_run(p).attrs["seed"] == 2
    other = tmp_path / "notes"
    other.mkdir()
    (other / "keep.txt").write_text("mine")
    with pytest.raises(InputFileError, match="not a run store"):
        RunStore.create(other, config_json=CONFIG_JSON, seed=1, overwrite=True)
    assert (other / "keep.txt").is_file()
    with pytest.raises(InputFileError, match="no run store"):
        RunStore.open_for_resume(tmp_path / "missing.zarr")
    with pytest.raises(ValueError, match="not valid JSON"):
        RunStore.create(tmp_path / "x.zarr", config_json="{nope", seed=1)


def _fake_run(out: Path, *extra: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONWARNINGS": "error"}
    return subprocess.Popen(
        [
            sys.executable,
            str(FAKE_RUN),
            str(out),
            "--steps",
            "150",
            "--checkpoint-every",
            "60",
            *extra,
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _finish(proc: subprocess.Popen[str]) -> None:
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert out.rstrip().endswith("done")


def _groups(path: Path) -> dict[str, xr.Dataset]:
    tree = open_run(path)
    return {g: tree[g].dataset.load() for g in list_groups(path) if tree[g].dataset.data_vars}


def test_kill_9_then_resume_gives_the_uninterrupted_rows(tmp_path: Path) -> None:
    ref = tmp_path / "ref.zarr"
    _finish(_fake_run(ref))
    killed = tmp_path / "killed.zarr"
    proc = _fake_run(killed, "--hold-at", "110")
    assert proc.stdout is not None
    for line in proc.stdout:  # kill between checkpoints 60 and 120, after snapshot B (100):
        if line.strip() == "hold 110":  # the writer waits there, so the kill lands at step 110
            proc.send_signal(signal.SIGKILL)
            break
    proc.communicate(timeout=60)  # reap and close the pipes
    assert proc.returncode == -signal.SIGKILL
    ck = ckpt.load_checkpoint(killed)
    assert ck is not None and ck.step == 60
    committed = zarr.open_group(str(killed / "ae_taps"), mode="r").attrs["committed_rows"]
    assert committed > ck.marks["ae_taps"]  # rows after the checkpoint that resume must drop
    assert (killed / "snapshots" / "B").is_dir()
    _finish(_fake_run(killed, "--resume"))
    want, got = _groups(ref), _groups(killed)
    assert sorted(want) == sorted(got)
    assert {"cracks", "ae_taps", "history", "snapshots/A", "snapshots/B"} <= set(got)
    for name in want:
        xr.testing.assert_identical(got[name], want[name])
    assert validate_store(killed) == []
    assert open_run(killed).attrs["complete"] is True
