"""The catalog does not depend on workers, batching or row order; CLI writes a valid group."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from mcsflow.ae.run import analyse_run
from mcsflow.ae.schema import validate_events
from mcsflow.ae.store import open_group
from mcsflow.ae.synthetic import random_store, write_store
from mcsflow.cli import app
from mcsflow.config.ae import AEConfig


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ae") / "r.zarr"
    random_store(path, 400, 60, seed=7, spacing=15.0, ae={"cluster": "contact"})
    return path


def test_catalog_makes_physical_sense(store: Path) -> None:
    ev = analyse_run(store, AEConfig(), workers=0, write=False)
    n = int(ev.attrs["n_cracks_used"])
    assert ev.sizes["event"] < n  # the dense store must produce clustered events
    assert int(ev.n_cracks.max()) >= 2
    assert np.all(ev.n_cracks.values >= 1)
    assert np.all(np.isfinite(ev.mw.values))
    assert np.all(np.diff(ev.start_step.values) >= 0)
    assert np.all(ev.peak_step.values >= ev.start_step.values)
    assert np.all(ev.peak_step.values <= ev.end_step.values)
    assert np.all(ev.n_tensile.values + ev.n_shear.values == ev.n_cracks.values)
    assert sorted(ev.member_crack.values.tolist()) == list(range(n))
    assert np.all(np.abs(ev.source_type.values) <= 100.0 + 1e-9)
    np.testing.assert_allclose(np.hypot(ev.m1, ev.m2) / np.sqrt(2.0), ev.m0, rtol=1e-12)
    validate_events(ev)


def test_batching_and_row_order_do_not_change_the_catalog(store: Path, tmp_path: Path) -> None:
    ref = analyse_run(store, AEConfig(), workers=0, write=False)
    small = analyse_run(store, AEConfig(cracks_per_task=7), workers=0, write=False)
    xr.testing.assert_identical(ref.drop_attrs(), small.drop_attrs())
    # shuffle the rows of every crack inside its block of ae_taps
    taps = open_group(store, "ae_taps")
    cr = open_group(store, "cracks")
    cols = {k: taps[k].values for k in taps.data_vars}
    rng = np.random.default_rng(3)
    perm = np.arange(taps.sizes["tap"])
    for s, c in zip(cr.tap_start.values, cr.tap_count.values, strict=True):
        perm[s : s + c] = s + rng.permutation(c)
    shuffled = tmp_path / "shuffled.zarr"
    write_store(
        shuffled,
        {k: cr[k].values for k in cr.data_vars},
        {k: v[perm] for k, v in cols.items()},
        int(taps.attrs["window_max"]),
        float(taps.attrs["timestep"]),
    )
    other = analyse_run(shuffled, AEConfig(), workers=0, write=False)
    xr.testing.assert_identical(ref.drop_attrs(), other.drop_attrs())


def test_same_catalog_with_one_and_two_workers(store: Path) -> None:
    cfg = AEConfig(cracks_per_task=50)
    ref = analyse_run(store, cfg, workers=0, write=False)
    one = analyse_run(store, cfg, workers=1, write=False)
    two = analyse_run(store, cfg, workers=2, write=False)
    xr.testing.assert_identical(ref, one)
    xr.testing.assert_identical(ref, two)


def test_cli_writes_and_replaces_the_events_group(store: Path) -> None:
    runner = CliRunner()
    r = runner.invoke(app, ["analyse", str(store), "--workers", "0", "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    ev = xr.open_zarr(store, group="events", zarr_format=3, consolidated=False)
    validate_events(ev)
    assert summary["n_events"] == ev.sizes["event"]
    assert ev.attrs["cluster_rule"].startswith("contact:")
    assert ev.m0.attrs["units"] == "N m"
    r = runner.invoke(
        app, ["analyse", str(store), "--workers", "0", "--cluster", "shared_disc", "--json"]
    )
    assert r.exit_code == 0, r.output
    ev2 = xr.open_zarr(store, group="events", zarr_format=3, consolidated=False)
    validate_events(ev2)
    assert ev2.attrs["cluster_rule"].startswith("shared_disc:")
    assert json.loads(ev2.attrs["ae_config"])["cluster"] == "shared_disc"
    assert ev2.sizes["event"] >= ev.sizes["event"]
    assert not [p for p in store.parent.iterdir() if p.name.startswith(f".{store.name}.")]
    # the store layer's validator accepts the written group (other groups: synthetic inputs)
    from mcsflow.io import validate_store

    problems = validate_store(store, strict=False)
    assert not [msg for msg in problems if msg.startswith("events")], problems


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["/nonexistent/r.zarr"], "not a Zarr v3 run store"),
        (["--window", "steps", "--window-steps", "61"], "window_max = 60"),
        (["--cluster", "nearest"], "ae.cluster: Input should be"),
        (["--workers", "1", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
    ],
)
def test_cli_errors_are_one_line(store: Path, args: list[str], needle: str) -> None:
    full = ["analyse", *(args if args[0].startswith("/") else [str(store), *args])]
    if "--workers" not in full and "--scheduler" not in full:
        full += ["--workers", "0"]
    r = CliRunner().invoke(app, full)
    assert r.exit_code == 2
    assert r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr


@pytest.mark.slow
def test_existing_scheduler_address(store: Path) -> None:
    """``--scheduler ADDR`` runs on a cluster someone else started (loopback here)."""
    from dask.distributed import LocalCluster

    from mcsflow.ae.parallel import LOCAL_CLUSTER_KW

    cfg = AEConfig(cracks_per_task=80)
    ref = analyse_run(store, cfg, workers=0, write=False)
    with LocalCluster(n_workers=2, **LOCAL_CLUSTER_KW) as cluster:
        got = analyse_run(store, cfg, scheduler=cluster.scheduler_address, write=False)
    xr.testing.assert_identical(ref, got)
