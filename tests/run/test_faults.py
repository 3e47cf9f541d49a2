"""Faults during a run: a disk that fills up mid-write ends the run with one line and a store
trimmed to its last commit, still valid and openable; after the disk is freed, ``--resume``
finishes it with the rows of an uninterrupted run."""

from __future__ import annotations

import errno
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

import mcsflow.io.writer as writer_mod
from mcsflow.cli import app
from mcsflow.io import committed_rows, open_run, validate_store
from tests.run.conftest import Reference, assert_same_store, run_cli


def test_disk_full_mid_write_then_resume(
    tmp_path: Path,
    specimen_store: Path,
    short_reference: Reference,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = writer_mod._resize_and_fill
    calls = {"n": 0}

    def counting_write(arrays: Any, buf: Any, start: int, stop: int) -> None:
        calls["n"] += 1
        return real(arrays, buf, start, stop)

    # how many writes a whole run makes: the disk fills up half-way through them
    monkeypatch.setattr(writer_mod, "_resize_and_fill", counting_write)
    args = ["run", str(short_reference.config), "--specimen", str(specimen_store)]
    res = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "count.zarr")])
    assert res.exit_code == 0, res.output
    fail_at = max(2, calls["n"] // 2)
    calls["n"] = 0

    def torn_write(arrays: Any, buf: Any, start: int, stop: int) -> None:
        calls["n"] += 1
        if calls["n"] < fail_at:
            return real(arrays, buf, start, stop)
        half = dict(list(arrays.items())[: len(arrays) // 2])
        real(half, buf, start, stop)  # half the variables land, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(writer_mod, "_resize_and_fill", torn_write)
    out = tmp_path / "full.zarr"
    res = CliRunner().invoke(app, [*args, "--out", str(out)])
    monkeypatch.undo()
    assert res.exit_code == 2, res.output
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and "No space left on device" in last
    assert "trimmed" in last and "Traceback" not in res.stderr
    assert validate_store(out) == []
    tree = open_run(out)
    for group in ("history", "cracks", "ae_taps"):
        assert tree[group].sizes[next(iter(tree[group].sizes))] == committed_rows(out, group)
    resumed = run_cli("run", short_reference.config, "--out", out, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr
    assert_same_store(out, short_reference.store)
