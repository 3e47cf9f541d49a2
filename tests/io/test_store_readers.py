"""Readers: open_run / open_group slice to the commit; write_group_atomic replaces groups."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr
from iohelpers import rows

from mcsflow.errors import InputFileError, McsflowError
from mcsflow.io import RunStore, list_groups, open_group, open_run, run_config, write_group_atomic


def test_fresh_store_opens_with_root_attrs(store: RunStore) -> None:
    tree = open_run(store.path)
    assert tree.attrs["mcsflow_schema_version"] == "3.0"  # layout 3.0: body ids, body taps
    assert tree.attrs["seed"] == 7
    assert tree.attrs["complete"] is False
    assert tree.attrs["scale"] == 0.1
    assert json.loads(tree.attrs["package_versions"])["zarr"] == zarr.__version__
    assert isinstance(tree.attrs["git_revision"], str) and tree.attrs["git_revision"]
    assert run_config(store.path) == {"study": {"name": "store test", "seed": 7}}
    for name, dim in {"history": "sample", "cracks": "crack", "ae_taps": "tap"}.items():
        assert tree[name].dataset.sizes[dim] == 0
    assert "_checkpoint" not in tree.children


def test_open_group_slices_to_commit(store: RunStore) -> None:
    store.cracks.append(rows("cracks", 0, 10))  # < one chunk: buffered, nothing committed
    assert open_group(store.path, "cracks").sizes["crack"] == 0
    store.cracks.append(rows("cracks", 10, 30))  # 40 rows: two whole chunks written
    ds = open_group(store.path, "cracks")
    assert ds.sizes["crack"] == 32
    np.testing.assert_array_equal(ds.step.values, rows("cracks", 0, 32)["step"])
    assert list(ds.data_vars)[:3] == ["step", "time", "x"]  # registry order
    store.flush(partial=True)
    ds = open_group(store.path, "cracks")
    assert ds.sizes["crack"] == 40
    for name, want in rows("cracks", 0, 40).items():
        np.testing.assert_array_equal(ds[name].values, want)
        assert ds[name].dtype == want.dtype


def test_registry_attrs_on_every_variable(store: RunStore) -> None:
    tree = open_run(store.path)
    for group in ("history", "cracks", "ae_taps"):
        for name, var in tree[group].dataset.data_vars.items():
            assert var.attrs["units"], (group, name)
            assert var.attrs["long_name"], (group, name)
    assert tree["cracks"].dataset["mode"].attrs["flag_meanings"] == "tension shear"


def test_arrays_longer_than_commit_are_hidden(store: RunStore) -> None:
    """A writer killed mid-flush leaves arrays of different lengths: readers still open."""
    store.cracks.append(rows("cracks", 0, 16))
    arr = zarr.open_array(str(store.path / "cracks" / "step"), mode="r+")
    arr.resize((48,))  # like a flush that resized one array and died
    ds = open_group(store.path, "cracks", retries=2)
    assert ds.sizes["crack"] == 16
    np.testing.assert_array_equal(ds.step.values, rows("cracks", 0, 16)["step"])
    assert open_run(store.path, retries=2)["cracks"].dataset.sizes["crack"] == 16
    with pytest.raises(ValueError, match="conflicting sizes"):
        xr.open_zarr(str(store.path), group="cracks", consolidated=False)


def test_not_a_store_is_one_line_error(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="not a Zarr v3 run store"):
        open_run(tmp_path)
    with pytest.raises(McsflowError, match="no group 'nope'"):
        open_group(_finished(tmp_path), "nope")


def _finished(tmp_path: Path) -> Path:
    s = RunStore.create(tmp_path / "f.zarr", config_json="{}", seed=1, chunk_rows=16)
    s.set_group_attrs("ae_taps", window_max=5, timestep=1e-6)
    s.history.append(rows("history", 0, 5))
    s.close(complete=True)
    return s.path


def test_write_group_atomic_replaces(store: RunStore) -> None:
    p = store.path
    a = xr.Dataset({"m0": ("event", np.arange(5.0))}, attrs={"rules": "one"})
    write_group_atomic(p, "events", a, registry=False)
    assert open_group(p, "events").sizes["event"] == 5
    b = xr.Dataset({"mw": ("event", np.arange(3.0))}, attrs={"rules": "two"})
    write_group_atomic(p, "events", b, registry=False)
    ds = open_group(p, "events")
    assert list(ds.data_vars) == ["mw"] and ds.sizes["event"] == 3 and ds.attrs["rules"] == "two"
    leftovers = [c.name for c in p.parent.iterdir() if c.name.startswith(f".{p.name}.")]
    assert leftovers == []
    assert "events" in list_groups(p)


def test_write_group_atomic_failure_keeps_old(store: RunStore) -> None:
    p = store.path
    write_group_atomic(p, "events", xr.Dataset({"m0": ("event", np.arange(5.0))}), registry=False)
    bad = xr.Dataset({"m0": ("event", np.arange(2.0))})
    with pytest.raises(ValueError):  # an encoding zarr rejects: fails before the swap
        write_group_atomic(p, "events", bad, registry=False, encoding={"m0": {"bogus": 1}})
    assert open_group(p, "events").sizes["event"] == 5
    assert [c.name for c in p.parent.iterdir() if c.name.startswith(f".{p.name}.")] == []


def test_write_group_atomic_checks_registry(store: RunStore) -> None:
    ds = xr.Dataset({"x": ("disc", np.zeros(3, dtype=np.float32))})
    with pytest.raises(ValueError, match="dtype"):
        write_group_atomic(store.path, "snapshots/A", ds)


def test_write_group_atomic_reserved_names(store: RunStore, tmp_path: Path) -> None:
    ds = xr.Dataset({"a": ("n", np.arange(2))})
    for name in ("_checkpoint", ".x", "", "a//b"):
        with pytest.raises(InputFileError):
            write_group_atomic(store.path, name, ds, registry=False)
    with pytest.raises(InputFileError, match="not a Zarr v3 run store"):
        write_group_atomic(tmp_path / "missing.zarr", "events", ds, registry=False)


def test_finished_store_opens_with_plain_xarray(tmp_path: Path) -> None:
    p = _finished(tmp_path)
    write_group_atomic(p, "events", xr.Dataset({"m0": ("event", np.arange(4.0))}), registry=False)
    tree = xr.open_datatree(str(p), engine="zarr")  # consolidated metadata, refreshed
    assert tree.attrs["complete"] is True
    assert tree["history"].dataset.sizes["sample"] == 5
    assert tree["events"].dataset.sizes["event"] == 4
    assert "_checkpoint" not in tree.children
    ours = open_run(p)
    xr.testing.assert_identical(ours["history"].dataset.load(), tree["history"].dataset.load())
