"""``workflows/paper_scale.py``: the pipeline end to end, resumable, with its results files.

Fast: the script's helpers, its bad-input exits, and the whole pipeline on the tiny test study
(``tests/run/small_study.toml``, about 720 discs, one thread): interrupted with SIGINT during
the run stage (exit 130, the run checkpoints), then the same command resumes it
(``mcsflow run --resume``), skips the finished generate stage and writes the results files.
Slow: the default study at scale 0.1, as the README's command runs it.
"""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import ModuleType

import pytest

from tests.run.conftest import Reference

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "workflows" / "paper_scale.py"
SMALL_STUDY = ROOT / "tests" / "run" / "small_study.toml"
REPORT_KEYS = ("table3", "cracks", "crack_growth", "mw", "gutenberg_richter")
TIMING_KEYS = ("generate", "run", "analyse", "report", "total")


def _load() -> ModuleType:
    spec = importlib.util.spec_from_file_location("paper_scale", SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["paper_scale"] = mod
    spec.loader.exec_module(mod)
    return mod


ps = _load()


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.update({"NO_COLOR": "1", "TERM": "dumb", "COLUMNS": "120"})
    return env


def _script(*args: str | Path) -> list[str]:
    return [sys.executable, str(SCRIPT), *map(str, args)]


def _run(*args: str | Path, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        _script(*args), capture_output=True, text=True, env=_env(), timeout=timeout, cwd=ROOT
    )


# ----------------------------------------------------------------------------- helpers
def test_tree_rss_counts_children() -> None:
    own = ps.tree_rss_bytes(os.getpid())
    assert own > 10 * 2**20  # this interpreter with numpy/pytest loaded: tens of MiB
    # the child holds its buffer until its stdin closes (no sleep to outlast)
    code = "import sys; b = bytearray(200 * 2**20); b[::4096] = b'x' * len(b[::4096]); "
    code += "sys.stdin.read()"
    child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 600
        grown = 0
        while time.monotonic() < deadline:
            grown = ps.tree_rss_bytes(os.getpid()) - own
            if grown > 150 * 2**20:
                break
            time.sleep(0.2)
        assert grown > 150 * 2**20  # the child's 200 MiB buffer is counted in the tree
    finally:
        child.communicate(input=b"")  # stdin closed: the child ends


def test_run_child_reports_peak_memory_and_exit_code() -> None:
    code = "import sys; b = bytearray(300 * 2**20); b[::4096] = b'x' * len(b[::4096]); sys.exit(3)"
    res = ps.run_child([sys.executable, "-c", code], "probe", lambda s: None, beat=0)
    assert res.code == 3
    assert res.peak_bytes > 300 * 2**20  # ru_maxrss of the child: its touched buffer
    assert res.seconds > 0


def test_heartbeat_reads_the_runs_progress_from_its_store(
    short_reference: Reference, tmp_path: Path
) -> None:
    """The run stage's heartbeat: the last committed history sample of the run store, the peak
    so far, and the rate between two beats; nothing from a store older than the attempt or
    from no store at all."""
    import numpy as np

    from mcsflow.io import open_group

    h = open_group(short_reference.store, "history").load()
    read = ps.RunProgress(short_reference.store, since=0.0)
    first = read()
    k = int(np.argmax(h.stress.values))
    assert first is not None and first.startswith(
        f"step {int(h.step[-1])}  ε {float(h.strain[-1]) * 1e3:.3f} ‰  "
        f"σ {float(h.stress[-1]) / 1e6:.3f} MPa  "
        f"peak {float(h.stress[k]) / 1e6:.3f} MPa at {float(h.strain[k]) * 1e3:.3f} ‰  "
        f"cracks {int(h.cracks_tensile[-1]) + int(h.cracks_shear[-1])} ("
    )
    assert "steps/s" not in first  # one reading: no rate yet
    assert "0 steps/s" in (read() or "")  # the finished store did not advance
    assert ps.RunProgress(short_reference.store, since=time.time() + 60.0)() is None
    assert ps.RunProgress(tmp_path / "none.zarr", since=0.0)() is None


def test_heartbeat_line_carries_the_detail() -> None:
    said: list[str] = []
    code = "import time; time.sleep(1.6)"
    ps.run_child([sys.executable, "-c", code], "run", said.append, 0.5, lambda: "step 7")
    assert said and all(line.endswith("; step 7") for line in said)
    assert all(line.startswith("run: ") and " so far, memory " in line for line in said)


def test_store_complete_and_sizes(tmp_path: Path) -> None:
    store = tmp_path / "s.zarr"
    assert not ps.store_complete(store)
    store.mkdir()
    meta = {"zarr_format": 3, "node_type": "group", "attributes": {"complete": False}}
    (store / "zarr.json").write_text(json.dumps(meta))
    assert not ps.store_complete(store)
    meta["attributes"]["complete"] = True
    (store / "zarr.json").write_text(json.dumps(meta))
    assert ps.store_complete(store)
    assert ps.dir_bytes(store) == len((store / "zarr.json").read_bytes())


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--scale", "0"], "--scale: 0.0 is outside (0, 1]"),
        (["--scale", "1.5"], "--scale: 1.5 is outside (0, 1]"),
        (["--threads", "0"], "--threads: 0 must be >= 1"),
        (["--study", "no_such.toml"], "--study no_such.toml: no such file"),
    ],
)
def test_bad_input_is_one_line_exit_2(args: list[str], needle: str, tmp_path: Path) -> None:
    proc = _run(*args, "--work", tmp_path / "w", "--results", tmp_path / "r", timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == f"paper_scale.py: {needle}"
    assert not (tmp_path / "w").exists() and not (tmp_path / "r").exists()


def test_default_study_is_calibrated_when_it_exists(tmp_path: Path) -> None:
    opt = ps.parse(["--work", str(tmp_path)])
    if ps.CALIBRATED.is_file():
        assert opt.study == ps.CALIBRATED and opt.calibrated is True
    else:
        assert opt.study == ps.UNCALIBRATED and opt.calibrated is False
        assert "uncalibrated" in opt.study_label


# ----------------------------------------------------------------------------- end to end
def _checkpoint_step(store: Path) -> int | None:
    import zarr

    try:
        ck = zarr.open_group(str(store), path="_checkpoint", mode="r", use_consolidated=False)
        cur = ck.attrs.get("current")
        if not cur:
            return None
        return int(zarr.open_group(str(store), path=f"_checkpoint/{cur}", mode="r").attrs["step"])
    except (FileNotFoundError, KeyError, ValueError, OSError):
        return None


HOLD_AT = 1500
"""The run stage is interrupted while it holds at this step (the runner's hold hook,
:data:`mcsflow.runner.HOLD_ENV`): inside the loading loop, between the checkpoints of steps 1000
(after the relaxation) and 2000, however slow the machine."""


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """The tiny study through the script: interrupted in the run stage, then resumed."""
    from mcsflow.runner import HOLD_ENV

    base = tmp_path_factory.mktemp("pipeline")
    work, results = base / "work", base / "results"
    marker = base / "hold"
    args = ("--study", SMALL_STUDY, "--scale", "0.06", "--threads", "1", "--workers", "0")
    args += ("--work", work, "--results", results, "--heartbeat", "0")
    proc = subprocess.Popen(
        _script(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=_env() | {HOLD_ENV: f"{HOLD_AT}:{marker}"}, cwd=ROOT,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 900
        while not marker.exists():  # the `mcsflow run` child holds at HOLD_AT
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, f"no hold at step {HOLD_AT} in 900 s"
            time.sleep(0.05)
        held_at = int(marker.read_text(encoding="utf-8"))
        checkpoint_at_hold = _checkpoint_step(work / "run.zarr")
        proc.send_signal(signal.SIGINT)  # the script forwards it to `mcsflow run`
        os.remove(marker)  # released: the run answers the SIGINT at this sample
        _, err1 = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    code1 = proc.returncode
    checkpoint_after = _checkpoint_step(work / "run.zarr")
    state1 = json.loads((work / "pipeline.json").read_text())
    second = _run(*args)  # without the hold hook
    return {
        "work": work,
        "results": results,
        "code1": code1,
        "err1": err1,
        "held_at": held_at,
        "checkpoints": (checkpoint_at_hold, checkpoint_after),
        "state1": state1,
        "second": second,
    }


def test_interrupt_exits_130_and_keeps_the_record(pipeline: dict) -> None:
    assert pipeline["code1"] == 130, pipeline["err1"]
    assert "run: interrupted after" in pipeline["err1"]
    assert pipeline["held_at"] == HOLD_AT
    # held: the checkpoint after the 1000 relaxation steps; then one where the SIGINT stopped it
    assert pipeline["checkpoints"] == (1000, HOLD_AT)
    st = pipeline["state1"]["stages"]
    assert st["generate"]["done"] is True and st["generate"]["seconds"] > 0
    assert st["run"]["done"] is False and st["run"]["attempts"] == 1
    assert st["run"]["seconds"] > 0


def test_same_command_resumes_and_finishes(pipeline: dict) -> None:
    second = pipeline["second"]
    assert second.returncode == 0, second.stderr
    err = second.stderr
    assert "generate: finished earlier" in err
    assert "resuming from its last checkpoint" in err and "--resume" in err
    state = json.loads((pipeline["work"] / "pipeline.json").read_text())
    assert all(state["stages"][s]["done"] for s in ps.STAGES)
    assert state["stages"]["run"]["attempts"] == 2
    assert state["stages"]["generate"]["attempts"] == 1  # not run again
    # the resumed run is complete and reached the study's strain limit
    assert ps.store_complete(pipeline["work"] / "run.zarr")
    assert state["stages"]["run"]["summary"]["stopped_by"]


def test_resumed_run_has_the_uninterrupted_rows(pipeline: dict, reference_run: Reference) -> None:
    """The interrupted-then-resumed run of the pipeline is the uninterrupted run, row for row:
    its history and cracks are, bit for bit, the first rows of the session's reference run
    (tests/conftest.py: the same specimen, seed and physics, one thread, run on past 4 per mille
    to its post-peak stop), whose rows up to 4 per mille cannot depend on where it stops. Only
    the AE tap windows of the cracks of the last W_max steps differ: the end of the run cut
    them (``tap_count``, and ``tap_start`` after them)."""
    import numpy as np
    import zarr

    from mcsflow.io import open_group

    run = pipeline["work"] / "run.zarr"
    hist = open_group(run, "history").load()
    ref = open_group(reference_run.store, "history").load()
    n = hist.sizes["sample"]
    assert 0 < n < ref.sizes["sample"]
    for var in hist.data_vars:
        a, b = hist[var].values, ref[var].values[:n]
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), f"history.{var}"
    last = int(hist["step"].values[-1])
    cracks = open_group(run, "cracks").load()
    ref = open_group(reference_run.store, "cracks").load()
    n = cracks.sizes["crack"]
    assert 0 < n == int(np.sum(ref["step"].values <= last))  # every crack up to its end
    window = int(zarr.open_group(str(run), path="ae_taps", mode="r").attrs["window_max"])
    whole = int(np.sum(cracks["step"].values <= last - window))  # windows the end did not cut
    assert whole > n // 2
    for var in cracks.data_vars:
        a, b = cracks[var].values, ref[var].values[:n]
        if var in ("tap_count", "tap_start"):
            a, b = a[:whole], b[:whole]
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), f"cracks.{var}"


def test_results_files(pipeline: dict) -> None:
    res = pipeline["results"]
    summary = json.loads((res / "typical_conditions_summary.json").read_text())
    for key in REPORT_KEYS:
        assert key in summary, key
    report = json.loads((pipeline["work"] / "report" / "summary.json").read_text())
    for key in REPORT_KEYS:
        assert summary[key] == report.get(key), key
    t = summary["timings"]
    assert set(t) == set(TIMING_KEYS)
    assert all(t[s] > 0 for s in TIMING_KEYS)
    assert t["total"] == pytest.approx(sum(t[s] for s in ps.STAGES), abs=0.05)
    state = json.loads((pipeline["work"] / "pipeline.json").read_text())
    assert t["run"] == pytest.approx(state["stages"]["run"]["seconds"], abs=0.01)
    # a python child with numpy, numba and zarr loaded: over 50 MiB, under 8 GiB
    assert 0.05 < summary["peak_memory_GiB"] < 8
    md = (res / "typical_conditions.md").read_text()
    assert md.startswith("# The paper's typical conditions at scale 0.06")
    assert "## Pipeline" in md and "## Where it differs from the paper" in md
    assert ".." not in md.replace("…", "")  # sentences end once
    sigma = summary["table3"]["peak_stress"]
    assert f"{sigma / 1e6:.3g} MPa against the paper's 4.8 MPa" in md
    links = [ln.split("](", 1)[1].rstrip(")") for ln in md.splitlines() if ln.startswith("![")]
    assert links and all((res / link).is_file() for link in links)


def test_work_folder_of_another_pipeline_is_refused(pipeline: dict) -> None:
    work = pipeline["work"]
    before = (work / "pipeline.json").read_text()
    other = _run("--study", SMALL_STUDY, "--scale", "0.05", "--work", work, timeout=60)
    assert other.returncode == 2
    assert other.stderr.strip().splitlines()[-1] == (
        f"paper_scale.py: {work}: holds a pipeline with other scale; use --fresh to start it "
        "again or another --work folder"
    )
    assert (work / "pipeline.json").read_text() == before


def test_rerun_after_finish_skips_every_stage(pipeline: dict) -> None:
    state_path = pipeline["work"] / "pipeline.json"
    before = json.loads(state_path.read_text())["stages"]
    args = ("--study", SMALL_STUDY, "--scale", "0.06", "--threads", "1", "--workers", "0")
    args += ("--heartbeat", "0")
    again = _run(*args, "--work", pipeline["work"], "--results", pipeline["results"])
    assert again.returncode == 0, again.stderr
    for s in ps.STAGES:
        assert f"{s}: finished earlier" in again.stderr
    after = json.loads(state_path.read_text())["stages"]
    assert {s: after[s]["attempts"] for s in ps.STAGES} == {
        s: before[s]["attempts"] for s in ps.STAGES
    }  # no stage command was started again


@pytest.mark.slow
def test_default_study_at_scale_0_1(tmp_path: Path) -> None:
    """The README's command at scale 0.1 (minutes on two cores): the whole pipeline."""
    proc = _run(
        "--scale", "0.1", "--work", tmp_path / "w", "--results", tmp_path / "r", timeout=3600
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "r" / "typical_conditions_summary.json").read_text())
    assert summary["mw"] is not None and summary["mw"]["n"] > 10
    assert summary["table3"]["peak_stress"] > 1e6  # a bonded specimen: MPa, not kPa
    assert summary["pipeline"]["scale"] == 0.1
