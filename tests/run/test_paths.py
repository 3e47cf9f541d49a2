"""`mcsflow run --perturbation K`: loading path K of a specimen, recorded in the run store.

The short reference run is path 0 of the session's specimen; path 1 is the same command with
``--perturbation 1``. One bonded sand disc starts 10⁻¹⁵ m away; nothing else of the specimen
differs, and before the peak the response is the same to far better than the paths' spread at
failure.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mcsflow.io import open_group, run_config, validate_store
from mcsflow.io.readers import root_attrs
from tests.run.conftest import Reference, run_cli


@pytest.fixture(scope="module")
def path_one(
    tmp_path_factory: pytest.TempPathFactory, specimen_store: Path, short_reference: Reference
) -> Path:
    out = tmp_path_factory.mktemp("path1") / "p1.zarr"
    args = ("run", short_reference.config, "--out", out, "--specimen", specimen_store)
    proc = run_cli(*args, "--perturbation", "1", "--json")
    assert proc.returncode == 0, proc.stderr
    return out


def test_one_sand_disc_starts_moved_and_the_store_says_which(
    path_one: Path, short_reference: Reference
) -> None:
    a = open_group(short_reference.store, "specimen").load()
    b = open_group(path_one, "specimen").load()
    assert list(a.data_vars) == list(b.data_vars)
    for var in a.data_vars:
        if var not in ("x", "y"):
            assert np.array_equal(a[var].values, b[var].values), var
    moved = np.flatnonzero((a["x"].values != b["x"].values) | (a["y"].values != b["y"].values))
    disc = int(b.attrs["perturbation_disc"])
    assert moved.tolist() == [disc]
    assert int(b["material"].values[disc]) == 0
    assert b.attrs["perturbation"] == 1
    dx = float(b["x"].values[disc] - a["x"].values[disc])
    dy = float(b["y"].values[disc] - a["y"].values[disc])
    assert (dx, dy) == (b.attrs["perturbation_dx"], b.attrs["perturbation_dy"])
    assert math.hypot(dx, dy) == pytest.approx(1e-15, rel=1e-2)
    assert "perturbation" not in a.attrs
    assert run_config(path_one)["study"]["perturbation"] == 1
    assert root_attrs(path_one)["complete"] is True
    assert validate_store(path_one) == []  # the move's attrs are in the specimen registry
    assert run_config(short_reference.store)["study"]["perturbation"] == 0


def test_before_the_peak_the_paths_agree(path_one: Path, short_reference: Reference) -> None:
    ha = open_group(short_reference.store, "history").load()
    hb = open_group(path_one, "history").load()
    n = min(ha.sizes["sample"], hb.sizes["sample"])
    sa, sb = ha["stress"].values[:n], hb["stress"].values[:n]
    assert n > 20
    # the move reaches the mechanics (a disc without contacts would move nothing but itself)
    assert not np.array_equal(sa, sb)
    # a 1e-15 m move against overlaps of about 1e-7 m: before the peak the response is the
    # same to within 1e-6 of the stress (measured: 3e-9), where paths at failure part by 1 %
    top = float(np.max(np.abs(sa)))
    assert float(np.max(np.abs(sa - sb))) < 1e-6 * top


def test_a_bad_perturbation_is_one_line(short_reference: Reference, tmp_path: Path) -> None:
    out = tmp_path / "bad.zarr"
    proc = run_cli("run", short_reference.config, "--out", out, "--perturbation", "-1")
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "study.perturbation" in proc.stderr and "greater than or equal to 0" in proc.stderr
    assert not out.exists()


def test_the_report_heads_with_the_path(path_one: Path, short_reference: Reference) -> None:
    from mcsflow.commands.report import _run_info

    info = _run_info(path_one, open_group(path_one, "history"))
    assert info["loading path"] == "1 (one bonded sand disc moved 1e-15 m before the run)"
    ref = _run_info(short_reference.store, open_group(short_reference.store, "history"))
    assert "loading path" not in ref
