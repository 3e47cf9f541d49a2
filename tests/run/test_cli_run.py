"""`mcsflow run` end to end through the real CLI (subprocesses): stop rule, store validity,
kill -9 and Ctrl-C with bit-identical resume, live reading, refusals before any store exists."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr

from mcsflow.io import committed_rows, open_group, open_run, validate_store
from mcsflow.runner import HOLD_ENV
from tests.run.conftest import (
    SHORT,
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


class Held:
    """A CLI run started with the runner's hold hook (:data:`mcsflow.runner.HOLD_ENV`): at each
    listed step it writes a marker file and waits until the test removes it."""

    def __init__(self, tmp: Path, steps: tuple[int, ...], *args: str | Path) -> None:
        self.marker = tmp / "hold"
        env = cli_env() | {HOLD_ENV: f"{','.join(map(str, steps))}:{self.marker}"}
        self.proc = subprocess.Popen(
            mcsflow_cmd(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=env,
        )  # fmt: skip

    def wait(self, timeout: float = 600.0) -> int:
        """Wait until the run holds; returns the step it holds at."""
        t0 = time.monotonic()
        while not self.marker.exists():
            if self.proc.poll() is not None:
                raise AssertionError(f"run ended before the hold: {self.proc.communicate()}")
            assert time.monotonic() - t0 < timeout, "timed out waiting for the hold"
            time.sleep(0.02)
        return int(self.marker.read_text(encoding="utf-8"))

    def release(self) -> None:
        os.remove(self.marker)

    def finish(self, timeout: float = 600.0) -> tuple[str, str]:
        try:
            return self.proc.communicate(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.communicate()


# Reference of the small study past its peak, measured over seven specimens of it (seeds
# 20260101 and 1-6, scale 0.06, one thread; mcsflow run with strain_limit 0.02, 2026-12-15):
#   σ_p  3.41-5.55 MPa, mean 4.46, sd 0.80 (18 %)
#   E₅₀  819-1044 MPa,  mean 928,  sd 81   (8.7 %)
#   ε_p  3.79-6.17 ‰,   mean 5.23, sd 0.73 (14 %)
#   cracks 56-220, mean 126, sd 52; tensile share 0.90-0.96, mean 0.93, sd 0.026
#   stop: post-peak in every one, after 10,600-17,400 steps
# One specimen is checked against mean ± 3 sd (a regression that moves the response by more
# than the specimen-to-specimen noise fails; one that moves it less cannot be told from it).
SIGMA_P = (4.46e6, 0.80e6)
E50 = (928e6, 81e6)
EPS_P = (5.23e-3, 0.73e-3)

# Mw of the analysed events (mcsflow analyse, defaults; store layout 3, body taps), measured
# over five specimens of the same run (seeds 20260101 and 1-4, 2026-12-18; 37-85 events each,
# at most one per run without a finite Mw: 98-100 % finite):
#   mean Mw  -6.97 … -6.78, mean -6.84, sd 0.076
#   min Mw   -7.60 … -7.41, mean -7.50, sd 0.086
#   max Mw   -6.08 … -5.95, mean -6.04, sd 0.056
# Checked against mean ± 3 sd as above: the mean Mw to ±0.23 (M0 to a factor 2.2, eq 21:
# Mw = 2/3 log10 M0 - 6), every finite Mw inside (-7.76, -5.87); tests/ae/test_real_run.py
# (slow) applies the same numbers to the typical conditions at this scale.
MW_MEAN = (-6.84, 0.076)
MW_RANGE = (-7.50 - 3 * 0.086, -6.04 + 3 * 0.056)


def _within(value: float, ref: tuple[float, float], k: float = 3.0) -> bool:
    return abs(value - ref[0]) <= k * ref[1]


def test_run_reaches_post_peak_stop_and_validates(reference_run: Reference) -> None:
    ref = reference_run
    s = ref.summary
    assert list(s) == SUMMARY_KEYS
    assert s["stopped_by"] == "post_peak"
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
    # the first sample under 0.7 peak after the peak ends it
    assert stress[-1] < 0.7 * stress[k] and np.all(stress[k:-1] >= 0.7 * stress[k])
    assert k < stress.size - 2  # a post-peak branch, not a last-sample peak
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


def test_real_run_mechanics_against_the_seed_spread(reference_run: Reference) -> None:
    """σ_p, E₅₀, ε_p and the crack counts of the reference run within 3 sd of the seven-seed
    spread above (macro parameters as ``mcsflow report`` computes them)."""
    from mcsflow.analysis import macro_parameters

    h = open_group(reference_run.store, "history").load()
    m = macro_parameters(h["strain"].values, h["stress"].values)
    assert _within(m.peak_stress, SIGMA_P), m.peak_stress
    assert _within(m.modulus_secant, E50), m.modulus_secant
    assert _within(m.peak_strain, EPS_P), m.peak_strain
    s = reference_run.summary
    assert 20 <= s["cracks"] <= 126 + 3 * 52
    assert 0.85 <= s["cracks_tensile"] / s["cracks"] <= 1.0


def test_real_run_through_analyse_and_report(reference_run: Reference, tmp_path: Path) -> None:
    """The engine's store through ``mcsflow analyse`` and ``mcsflow report``: every crack is
    in one event, the events' Mw within the seed spread above, and the report's Table-3
    numbers are the run's own."""
    import shutil

    store = tmp_path / "run.zarr"
    shutil.copytree(reference_run.store, store)
    proc = run_cli("analyse", store, "--json", "--workers", "0")
    assert proc.returncode == 0, proc.stderr
    events = open_group(store, "events").load()
    n_ev = events.sizes["event"]
    assert 0 < n_ev <= reference_run.summary["cracks"]
    assert int(events["n_cracks"].values.sum()) == reference_run.summary["cracks"]
    mw = events["mw"].values
    finite = np.isfinite(mw)
    assert finite.sum() >= 0.9 * mw.size  # M0 = 0 (no Mw) is rare: 0-2 % measured
    mw = mw[finite]
    assert _within(float(np.mean(mw)), MW_MEAN), float(np.mean(mw))
    assert MW_RANGE[0] < float(mw.min()) and float(mw.max()) < MW_RANGE[1], (mw.min(), mw.max())
    rep = run_cli("report", store, "--json")
    assert rep.returncode == 0, rep.stderr
    summary = json.loads(rep.stdout.strip().splitlines()[-1])
    t3 = summary["table3"]
    assert t3["peak_stress"] == reference_run.summary["peak_stress_Pa"]
    assert t3["peak_strain"] == reference_run.summary["peak_strain"]
    assert summary["ae_status"] == "ok"
    assert validate_store(store) == []


@dataclass
class LiveThenKilled:
    """The short run read live while it holds at :data:`READ_AT`, then killed (``kill -9``)
    while it holds at :data:`KILL_AT`, then resumed: what the tests below assert on."""

    out: Path
    seen: list[int]
    """Every history size a reader saw, in order."""
    at_hold: list[tuple[int, int]]
    """(held step, history rows visible then) at each read hold."""
    checkpoint_at_kill: int | None
    last_row_at_kill: int
    kill_code: int
    complete_after_kill: bool
    resumed: subprocess.CompletedProcess[str]


READ_AT = (1400, 1800, 2200)
KILL_AT = 2300


@pytest.fixture(scope="module")
def live_then_killed(
    tmp_path_factory: pytest.TempPathFactory, specimen_store: Path, short_reference: Reference
) -> LiveThenKilled:
    """One short run serves the live-reader and the kill -9 tests (one run instead of two).

    A reader in this process opens the store while the run holds at 1400, 1800 and 2200 and as
    often as it can in between; at the hold of step 2300 the run is killed, then resumed."""
    tmp = tmp_path_factory.mktemp("live_kill")
    out = tmp / "live.zarr"
    ref_steps = open_group(short_reference.store, "history")["step"].values
    args = ("run", short_reference.config, "--out", out, "--specimen", specimen_store, "--json")
    run = Held(tmp, (*READ_AT, KILL_AT), *args)
    seen: list[int] = []
    at_hold: list[tuple[int, int]] = []
    try:
        for _ in READ_AT:
            while not run.marker.exists() and run.proc.poll() is None:
                if _checkpoint_step(out) is not None:  # reads while the run writes
                    h = open_run(out)["history"]
                    steps = h["step"].values
                    assert steps.shape == (h.sizes["sample"],)
                    np.testing.assert_array_equal(steps, ref_steps[: steps.size])
                    seen.append(steps.size)
                time.sleep(0.01)
            step = run.wait()
            n = open_run(out)["history"].sizes["sample"]
            at_hold.append((step, n))
            seen.append(n)
            run.release()
        assert run.wait() == KILL_AT
        ck = _checkpoint_step(out)
        last = int(open_group(out, "history")["step"].values[-1])
        run.proc.kill()
    finally:
        run.finish()
    complete = zarr.open_group(str(out), mode="r").attrs["complete"]
    resumed = run_cli("run", short_reference.config, "--out", out, "--resume", "--json")
    return LiveThenKilled(out, seen, at_hold, ck, last, run.proc.returncode, complete, resumed)


def test_live_reader_sees_rows_while_the_run_writes(
    live_then_killed: LiveThenKilled, short_reference: Reference
) -> None:
    """A reader in another process opens the store while the short run holds at steps 1400,
    1800 and 2200: exactly the rows of the earlier samples are visible (live flush on every
    sample); the views taken as often as it can in between are exact prefixes of the final
    rows (checked as they were read) and never shrink."""
    r = live_then_killed
    ref_steps = open_group(short_reference.store, "history")["step"].values
    assert [step for step, _ in r.at_hold] == list(READ_AT)
    for step, n in r.at_hold:
        assert n == int(np.sum(ref_steps < step)), (step, n)  # every earlier sample, no more
    assert r.seen == sorted(r.seen) and len(set(r.seen)) >= 3


def test_kill9_then_resume_gives_the_same_rows(
    live_then_killed: LiveThenKilled, short_reference: Reference
) -> None:
    """kill -9 while the short run holds at step 2300: its checkpoint is the one of step 2000
    and the history rows 2100-2200 after it are committed (live flush on every sample), so the
    resume has rows to drop; the resumed store is the uninterrupted one, bit for bit."""
    r = live_then_killed
    assert r.checkpoint_at_kill == 2000
    assert r.last_row_at_kill == 2200  # committed past the checkpoint
    assert r.kill_code == -signal.SIGKILL
    assert r.complete_after_kill is False
    assert r.resumed.returncode == 0, r.resumed.stderr
    summary = json.loads(r.resumed.stdout.strip().splitlines()[-1])
    ref = {k: v for k, v in short_reference.summary.items() if k != "seconds"}
    assert {k: v for k, v in summary.items() if k != "seconds"} == ref
    assert validate_store(r.out) == []
    assert_same_store(r.out, short_reference.store)


def test_sigint_checkpoints_exits_130_and_resumes(
    tmp_path: Path, specimen_store: Path, short_reference: Reference
) -> None:
    """Ctrl-C while the short run holds at step 1500 (between checkpoints): it is answered at
    that sample with a checkpoint there, exit code 130 and a one-line hint; the resume is bit
    for bit the uninterrupted run."""
    cfg = short_reference.config
    out = tmp_path / "interrupted.zarr"
    run = Held(tmp_path, (1500,), "run", cfg, "--out", out, "--specimen", specimen_store)
    try:
        assert run.wait() == 1500
        run.proc.send_signal(signal.SIGINT)
        run.release()
        _, err = run.finish()
    finally:
        run.finish()
    assert run.proc.returncode == 130, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("interrupted at step 1500: checkpoint saved") and "--resume" in last
    assert _checkpoint_step(out) == 1500  # the checkpoint is at the step it stopped
    assert committed_rows(out, "history") == open_group(out, "history").sizes["sample"]
    assert open_group(out, "history")["step"].values[-1] == 1500
    # `mcsflow status` of the interrupted store: not finished, at its checkpoint
    st = run_cli("status", out, "--json")
    assert st.returncode == 0, st.stderr
    got = json.loads(st.stdout)
    assert (got["complete"], got["step"], got["checkpoint_step"]) == (False, 1500, 1500)
    line = run_cli("status", out).stdout.strip()
    assert line.startswith(f"{out}: not finished; step 1500  ")
    assert line.endswith("; last checkpoint at step 1500")
    resumed = run_cli("run", cfg, "--out", out, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr
    assert_same_store(out, short_reference.store)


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


def test_log_gets_plain_progress_lines(
    tmp_path: Path, specimen_store: Path, short_reference: Reference
) -> None:
    """stderr to a pipe (not a terminal), ``--progress-every 0``: one plain line per history
    sample, each naming that sample's step, strain, stress and cracks, and the peak so far;
    stdout keeps the summary paragraph."""
    out = tmp_path / "logged.zarr"
    proc = run_cli(
        "run", short_reference.config, "--out", out, "--specimen", specimen_store,
        "--progress-every", "0",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("step ")]
    h = open_group(out, "history").load()
    assert len(lines) == h.sizes["sample"]
    peak = -np.inf
    for line, k in zip(lines, range(h.sizes["sample"]), strict=True):
        step, strain, stress = int(h.step[k]), float(h.strain[k]), float(h.stress[k])
        peak = max(peak, stress)
        cracks = int(h.cracks_tensile[k]) + int(h.cracks_shear[k])
        assert line.startswith(
            f"step {step}  ε {strain * 1e3:.3f} ‰  σ {stress / 1e6:.3f} MPa  "
            f"peak {peak / 1e6:.3f} MPa"
        ), (k, line)
        assert f"  cracks {cracks} (" in line
    assert "Peak stress" in proc.stdout


def test_negative_progress_interval_is_refused(tmp_path: Path, specimen_store: Path) -> None:
    out = tmp_path / "never.zarr"
    proc = run_cli(
        "run", SMALL_STUDY, "--out", out, "--specimen", specimen_store, "--progress-every", "-5"
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: --progress-every: must be >= 0 seconds, got -5.0"
    ]
    assert not out.exists()


def test_status_of_a_finished_run(short_reference: Reference) -> None:
    """`mcsflow status --json` of a finished store: its last history sample, the peak of its
    history, no checkpoint left; the plain line says the same."""
    st = run_cli("status", short_reference.store, "--json")
    assert st.returncode == 0, st.stderr
    got = json.loads(st.stdout)
    h = open_group(short_reference.store, "history").load()
    k = int(np.argmax(h.stress.values))
    assert got["complete"] is True and got["checkpoint_step"] is None
    assert got["samples"] == h.sizes["sample"]
    assert got["step"] == int(h.step[-1]) == short_reference.summary["steps"]
    assert (got["stress"], got["strain"]) == (float(h.stress[-1]), float(h.strain[-1]))
    assert (got["peak_stress"], got["peak_strain"]) == (float(h.stress[k]), float(h.strain[k]))
    assert got["peak_stress"] == short_reference.summary["peak_stress_Pa"]
    assert got["cracks_tensile"] + got["cracks_shear"] == short_reference.summary["cracks"]
    line = run_cli("status", short_reference.store).stdout.strip()
    assert line.startswith(f"{short_reference.store}: finished; step {got['step']}  ")
    assert "; history written " in line and "checkpoint" not in line


def test_status_of_what_is_not_a_run_store(tmp_path: Path, specimen_store: Path) -> None:
    for path, needle in (
        (specimen_store, "not a run store (no history group)"),
        (tmp_path / "none.zarr", "not a Zarr v3 run store (no zarr.json)"),
    ):
        proc = run_cli("status", path)
        assert proc.returncode == 2
        assert proc.stderr.strip().splitlines() == [f"error: {path}: {needle}"]


def test_relax_time_relaxes_the_steps_it_spans(
    tmp_path: Path, specimen_store: Path, short_reference: Reference
) -> None:
    """``loading.relax_time`` = 1000 Δt gives the short run's relaxation of ``relax_steps`` =
    1000 exactly: the same store, bit for bit, and the same summary."""
    dt = float(open_group(short_reference.store, "cracks").attrs["timestep"])
    loading = {**SHORT["loading"], "relax_steps": 2000, "relax_time": 1000 * dt}
    cfg = study_variant(tmp_path, "timed", loading=loading, output=SHORT["output"])
    out = tmp_path / "timed.zarr"
    proc = run_cli("run", cfg, "--out", out, "--specimen", specimen_store, "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    ref = {k: v for k, v in short_reference.summary.items() if k != "seconds"}
    assert {k: v for k, v in summary.items() if k != "seconds"} == ref
    assert_same_store(out, short_reference.store)
