"""`mcsflow ensemble` on tiny specimens: 3 members on a 2-worker cluster, a rerun that skips
finished members, a member that raises is retried and then reported while the others finish."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from mcsflow.calibrate.ensemble import member_store, open_ensemble, run_ensemble
from mcsflow.calibrate.member import record_path, run_member
from mcsflow.io import list_groups, open_group
from tests.calibrate.conftest import FIRST_SEED, SEEDS, Ensemble, mcsflow

HEADLINE = ("peak_stress", "modulus", "peak_strain")
# the session ensemble compiles the numba kernels in each worker when the cache is cold: on a
# loaded 2-core machine that alone took over 15 minutes (measured), beyond the suite's default
# slow: the 3-member Dask ensemble on the tiny study is ~2 min of the 2-core CI budget (measured
# on a clean clone, idle machine); run with -m slow
pytestmark = [pytest.mark.timeout(2400), pytest.mark.slow]


def test_three_members_each_a_complete_analysed_store(ensemble_run: Ensemble) -> None:
    s = ensemble_run.summary
    assert s["members"] == SEEDS and s["ok"] == SEEDS and s["failed"] == []
    ds = open_ensemble(ensemble_run.out / "ensemble.zarr")
    assert ds.sizes["member"] == SEEDS
    assert list(ds["seed"].values) == [FIRST_SEED + i for i in range(SEEDS)]
    assert list(ds["status"].values) == [0] * SEEDS  # flag_meanings "ok failed"
    for seed in ds["seed"].values:
        store = member_store(ensemble_run.out, int(seed))
        groups = set(list_groups(store))
        assert {"history", "cracks", "events", "analysis"} <= groups
        # the ensemble row is the member's own analysis group, read back independently
        an = open_group(store, "analysis").load()
        row = ds.sel(member=int(np.nonzero(ds["seed"].values == seed)[0][0]))
        assert float(row["peak_stress"]) == float(an["peak_stress"])
        assert float(row["modulus"]) == float(an["modulus_secant"])
        assert int(row["events"]) == int(an["n_events"])
    # different specimens: the members differ (a seed that did not reach the specimen would not)
    assert np.unique(ds["peak_stress"].values).size == SEEDS
    assert (ensemble_run.out / "ensemble_band.png").stat().st_size > 10_000


def test_summary_is_mean_std_and_t_interval_of_the_members(ensemble_run: Ensemble) -> None:
    ds = open_ensemble(ensemble_run.out / "ensemble.zarr")
    for name in HEADLINE:
        v = ds[name].values
        got = ensemble_run.summary[name]
        assert got["mean"] == pytest.approx(v.mean(), rel=1e-12)
        assert got["std"] == pytest.approx(v.std(ddof=1), rel=1e-12)
        half = stats.t.ppf(0.975, SEEDS - 1) * v.std(ddof=1) / np.sqrt(SEEDS)
        assert got["ci95"] == pytest.approx([v.mean() - half, v.mean() + half], rel=1e-12)
    # physical sanity of a bonded specimen under compression (Table 3 order of magnitude)
    assert 1e6 < ensemble_run.summary["peak_stress"]["mean"] < 2e7
    assert 1e8 < ensemble_run.summary["modulus"]["mean"] < 1e10


def test_rerun_skips_finished_members(ensemble_run: Ensemble) -> None:
    stamps = {p: p.stat().st_mtime_ns for p in ensemble_run.out.glob("seed-*.zarr.json")}
    assert len(stamps) == SEEDS
    proc = mcsflow(
        "ensemble", ensemble_run.study, "--seeds", SEEDS, "--out", ensemble_run.out,
        "--workers", 1, "--json",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    again = json.loads(proc.stdout.strip().splitlines()[-1])
    assert again["reused"] == SEEDS and again["ok"] == SEEDS
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps  # no member was touched
    for name in HEADLINE:
        assert again[name] == ensemble_run.summary[name]


def failing_member(study, seed, store, threads, *, bad: int, log: str):  # type: ignore[no-untyped-def]
    """A member function that raises for seed ``bad`` (every attempt is logged to ``log``)."""
    if seed == bad:
        with open(log, "a", encoding="utf-8") as fh:
            fh.write(f"{seed}\n")
        raise RuntimeError(f"injected failure of seed {seed}")
    return run_member(study, seed, store, threads)


def test_failing_member_is_retried_then_reported_others_kept(
    ensemble_run: Ensemble, tmp_path: Path
) -> None:
    import functools

    import cloudpickle

    from mcsflow.calibrate.cluster import ClusterSpec, dask_client
    from mcsflow.config import load_study

    # a copy of the finished ensemble; one member loses its record, so it is analysed again on
    # a worker while the extra member (seed bad) fails
    out = tmp_path / "ens"
    shutil.copytree(ensemble_run.out, out)
    redo = FIRST_SEED + 1
    record_path(member_store(out, redo)).unlink()
    bad = FIRST_SEED + SEEDS
    log = tmp_path / "attempts.txt"
    fn = functools.partial(failing_member, bad=bad, log=str(log))
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        study = load_study(ensemble_run.study)
        spec = ClusterSpec(workers=2, threads=1, retries=2)
        seeds = [FIRST_SEED + i for i in range(SEEDS + 1)]
        with dask_client(spec) as client:
            res = run_ensemble(study, seeds, out, client, retries=2, member_fn=fn, figure=False)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert log.read_text().split() == [str(bad)] * 3  # first attempt + 2 retries
    s = res.summary
    assert s["members"] == SEEDS + 1 and s["ok"] == SEEDS
    err = f"RuntimeError: injected failure of seed {bad}"
    assert s["failed"] == [{"seed": bad, "path": 0, "error": err}]
    ds = open_ensemble(out / "ensemble.zarr")
    assert list(ds["status"].values) == [0] * SEEDS + [1]
    assert ds["status"].attrs["flag_meanings"] == "ok failed"
    assert np.isnan(ds["peak_stress"].values[-1])
    # the member analysed again gives the same numbers; the statistics use the 3 good members
    assert record_path(member_store(out, redo)).is_file()
    for name in HEADLINE:
        assert s[name]["mean"] == pytest.approx(ensemble_run.summary[name]["mean"], rel=1e-12)
