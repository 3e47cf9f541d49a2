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

FULL_AT = 2200
"""Step of the history sample whose write fills the disk: half-way through the short run (3,300
steps), after its checkpoint of step 2000, so the resume has committed rows to drop."""


def test_disk_full_mid_write_then_resume(
    tmp_path: Path,
    specimen_store: Path,
    short_reference: Reference,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = writer_mod._resize_and_fill
    torn = {"at": -1}

    def torn_write(arrays: Any, buf: Any, start: int, stop: int) -> None:
        # the disk fills up at the history write of the first sample past FULL_AT (the short
        # run commits every sample): half the variables land, then the write fails
        history = "lateral_strain" in buf
        last = int(buf["step"][stop - start - 1]) if history else -1
        if torn["at"] < 0 and last >= FULL_AT:
            torn["at"] = last
            half = dict(list(arrays.items())[: len(arrays) // 2])
            real(half, buf, start, stop)
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(arrays, buf, start, stop)

    args = ["run", str(short_reference.config), "--specimen", str(specimen_store)]
    monkeypatch.setattr(writer_mod, "_resize_and_fill", torn_write)
    out = tmp_path / "full.zarr"
    res = CliRunner().invoke(app, [*args, "--out", str(out)])
    monkeypatch.undo()
    assert res.exit_code == 2, res.output
    assert torn["at"] == FULL_AT  # the fault came where it was put, half-way through the run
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
