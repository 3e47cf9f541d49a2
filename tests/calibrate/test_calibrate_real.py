"""Slow checks on real (tiny) runs: one calibration step moves sigma_p and E toward their
targets; a worker killed by its member is replaced, the member reported, the others kept."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from mcsflow.config import load_study
from tests.calibrate.conftest import mcsflow, tiny_study

# Table 3 of the lab: the tiny specimen starts about 20 % weaker and 35 % softer than these
TARGETS = {"peak_stress": 4.61e6, "modulus": 1.32e9}


@pytest.mark.slow
def test_one_calibration_step_moves_sigma_p_and_e_toward_targets(tmp_path: Path) -> None:
    study = tiny_study(tmp_path)
    out = tmp_path / "cal"
    targets = [f"--target={k}={v}" for k, v in TARGETS.items()]
    proc = mcsflow(
        "calibrate", study, *targets, "--seeds", 2, "--max-evals", 2, "--tol", 0.01,
        "--workers", 2, "--threads", 1, "--out", out, "--json", timeout=3000,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    line = json.loads(proc.stdout.strip().splitlines()[-1])
    assert line["evaluations"] == 2
    prog = json.loads((out / "progress.json").read_text())
    for k, v in TARGETS.items():
        before = abs(prog[0][k]["mean"] / v - 1)
        after = abs(prog[1][k]["mean"] / v - 1)
        assert after < before, (k, before, after)
    # the step went the way the physics says: stiffer (E low), and the calibrated study runs
    assert prog[1]["factors"]["stiffness"] > 1.0
    assert load_study(out / "calibrated.toml").study.seed == load_study(study).study.seed


def dying_member(study, seed, store, threads, *, bad: int):  # type: ignore[no-untyped-def]
    """Kills its worker process for seed ``bad`` (as the OOM killer would)."""
    from mcsflow.calibrate.member import run_member

    if seed == bad:
        os._exit(1)
    return run_member(study, seed, store, threads)


@pytest.mark.slow
def test_killed_worker_loses_no_other_member(tmp_path: Path) -> None:
    import functools

    import cloudpickle

    from mcsflow.calibrate.cluster import ClusterSpec, dask_client
    from mcsflow.calibrate.ensemble import run_ensemble

    study = load_study(tiny_study(tmp_path))
    seeds = [20260101, 20260102]
    fn = functools.partial(dying_member, bad=seeds[1])
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        with dask_client(ClusterSpec(workers=2, threads=1, retries=1)) as client:
            res = run_ensemble(study, seeds, tmp_path / "ens", client, retries=1, member_fn=fn)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    s = res.summary
    assert s["ok"] == 1 and [f["seed"] for f in s["failed"]] == [seeds[1]]
    assert "KilledWorker" in s["failed"][0]["error"]
    assert s["peak_stress"]["n"] == 1
