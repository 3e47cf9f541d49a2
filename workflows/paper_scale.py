#!/usr/bin/env python3
"""The paper's model end to end: generate -> run -> analyse -> report, resumable, timed.

Usage (from the repository root, with the project's interpreter)::

    .venv/bin/python workflows/paper_scale.py                 # scale 1, the paper's model
    .venv/bin/python workflows/paper_scale.py --scale 0.1 --results /tmp/s01

Study: ``workflows/typical_conditions_calibrated.toml`` when it exists, else the uncalibrated
``workflows/typical_conditions.toml`` (the script says which; ``--study`` chooses another).
Each stage is one ``mcsflow`` command in a child process, its stores in the work folder
(``--work``, default ``workflows/runs/typical_conditions-s<scale>``):

1. ``generate`` -> ``specimen.zarr`` (skipped with ``--specimen``, which reuses a store)
2. ``run``      -> ``run.zarr`` (``mcsflow run --resume`` when an unfinished store is there)
3. ``analyse``  -> the ``events`` group of ``run.zarr``
4. ``report``   -> ``report/`` (figures, ``summary.json``, ``report.md``)

Every ``--heartbeat`` seconds (default 60) a line gives the stage's wall time, memory and the
machine's load; during the run it also gives the run's progress, read from the live run store
(its committed ``history`` rows): step, strain, stress, the peak so far, cracks and steps/s.

``pipeline.json`` in the work folder records each finished stage with its wall time and peak
memory, so running the same command again after an interruption (Ctrl-C, a crash, a killed
machine) skips what is finished and resumes the run from its last checkpoint. Wall times add up
over attempts; ``total`` is their sum (time spent between attempts is not counted). Peak
memory: the largest of the child's own peak RSS (``os.wait4``) and the summed RSS of the child
and every process it started (sampled from ``/proc`` every 0.5 s: Dask workers of ``analyse``
count; pages shared between processes count once per process, so this is an upper bound).

Finally ``typical_conditions.md``, ``typical_conditions_summary.json`` and the figures
(``typical_conditions_figures/``) go into ``--results`` (default ``workflows/results``): the
report's numbers beside the paper's, the differences, per-stage wall time and memory, store size
and the machine. Exit codes: 0 done, 2 bad input, 130 interrupted (resume with the same
command), otherwise the failing stage's code.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
CALIBRATED = HERE / "typical_conditions_calibrated.toml"
UNCALIBRATED = HERE / "typical_conditions.toml"
STAGES = ("generate", "run", "analyse", "report")
STATE_VERSION = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
GIB = 1024.0**3
REPORT_KEYS = ("table3", "cracks", "crack_growth", "mw", "gutenberg_richter")


class PipelineError(Exception):
    """Bad input or an unusable work folder: one line for the user, exit code 2."""


# --------------------------------------------------------------------------- memory sampling
def _children(pid: int) -> list[int]:
    out: list[int] = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for tid in tasks:
        try:
            with open(f"/proc/{pid}/task/{tid}/children", encoding="ascii") as fh:
                out.extend(int(c) for c in fh.read().split())
        except OSError:
            continue
    return out


def _rss_bytes(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def tree_rss_bytes(pid: int) -> int:
    """Summed resident memory [bytes] of ``pid`` and all its descendants (0 without /proc)."""
    total, todo, seen = 0, [pid], set()
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        total += _rss_bytes(p)
        todo.extend(_children(p))
    return total


class Sampler(threading.Thread):
    """Samples the process tree's RSS every 0.5 s; a heartbeat line every ``beat`` s, ending
    with what ``detail()`` says (if anything: the run's progress)."""

    def __init__(
        self,
        pid: int,
        label: str,
        say: Callable[[str], None],
        beat: float,
        detail: Callable[[], str | None] | None = None,
    ) -> None:
        super().__init__(daemon=True)
        self.pid, self.label, self.say, self.beat = pid, label, say, beat
        self.detail = detail
        self.peak = 0
        self.stop = threading.Event()
        self.t0 = time.perf_counter()

    def run(self) -> None:
        next_beat = self.t0 + self.beat
        while not self.stop.wait(0.5):
            rss = tree_rss_bytes(self.pid)
            self.peak = max(self.peak, rss)
            now = time.perf_counter()
            if self.beat > 0 and now >= next_beat:
                next_beat = now + self.beat
                extra = self.detail() if self.detail is not None else None
                self.say(
                    f"{self.label}: {_hms(now - self.t0)} so far, memory {rss / GIB:.2f} GiB, "
                    f"load {os.getloadavg()[0]:.1f}" + (f"; {extra}" if extra else "")
                )


class RunProgress:
    """The run's progress read from its live store (``mcsflow.io.status.run_status``: the
    committed ``history`` rows): the latest sample, the peak so far and the rate since the
    previous call.

    A store whose history is older than ``since`` (a wall-clock time, ``time.time()``) is not
    this attempt's: one about to be replaced by ``--overwrite`` says nothing until its new
    history exists.
    """

    def __init__(self, store: Path, since: float) -> None:
        self.store, self.since = store, since
        self.last: tuple[float, int] | None = None

    def __call__(self) -> str | None:
        from mcsflow.errors import InputFileError
        from mcsflow.io.status import run_status
        from mcsflow.loading.progress import sample_line

        try:
            if (self.store / "history" / "zarr.json").stat().st_mtime < self.since:
                return None
            st = run_status(self.store)
        except (OSError, InputFileError, KeyError, ValueError):
            return None  # not written yet, or mid-flush: the next beat tries again
        if st.step is None:
            return None
        now = time.perf_counter()
        rate = float("nan")
        if self.last is not None and now > self.last[0]:
            rate = (st.step - self.last[1]) / (now - self.last[0])
        self.last = (now, st.step)
        return sample_line(st, rate)


# --------------------------------------------------------------------------- stages
@dataclass
class StageResult:
    """One child process: exit code, wall time [s], peak memory [bytes], stdout."""

    code: int
    seconds: float
    peak_bytes: int
    stdout: str
    load: tuple[float, float]


def run_child(
    cmd: Sequence[str],
    label: str,
    say: Callable[[str], None],
    beat: float,
    detail: Callable[[], str | None] | None = None,
) -> StageResult:
    """Run ``cmd`` (stderr passes through: the command's own progress), sampling memory.

    SIGINT reaching this process is forwarded to the child (a run checkpoints on it) and the
    child is waited for; the caller sees its exit code (130 for an interrupted run).
    """
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.Popen(list(cmd), stdout=subprocess.PIPE, text=True, encoding="utf-8")
    sampler = Sampler(proc.pid, label, say, beat, detail)
    sampler.start()
    chunks: list[str] = []
    reader = threading.Thread(target=lambda: chunks.append(proc.stdout.read()), daemon=True)  # type: ignore[union-attr]
    reader.start()
    interrupted = False
    while True:
        # polled, not a blocking wait: a SIGINT that the kernel hands to the sampler or reader
        # thread is only acted on when the main thread runs Python code again
        try:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid != 0:
                break
            time.sleep(0.05)
        except KeyboardInterrupt:
            interrupted = True
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        except ChildProcessError:  # reaped elsewhere: no usage figures
            status, usage = 0, None
            break
    code = os.waitstatus_to_exitcode(status) if usage is not None else (proc.returncode or 0)
    proc.returncode = code
    seconds = time.perf_counter() - t0
    sampler.stop.set()
    sampler.join()
    reader.join(timeout=10)
    if proc.stdout is not None:
        proc.stdout.close()
    own = int(usage.ru_maxrss) * 1024 if usage is not None else 0  # Linux: KiB
    if interrupted and code == 0:
        code = EXIT_INTERRUPTED
    return StageResult(code, seconds, max(own, sampler.peak), "".join(chunks), (load0, 0.0))


def _last_json(stdout: str) -> dict[str, Any]:
    for line in reversed(stdout.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                break
    return {}


def _root_attrs(store: Path) -> dict[str, Any]:
    try:
        meta = json.loads((store / "zarr.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return dict(meta.get("attributes", {}))


def store_complete(store: Path) -> bool:
    """True when ``store`` is a Zarr store whose root attr ``complete`` is true."""
    return _root_attrs(store).get("complete") is True


def dir_bytes(path: Path) -> int:
    """Bytes of all files under ``path`` (0 if missing)."""
    if not path.exists():
        return 0
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def _hms(s: float) -> str:
    s = max(0.0, s)
    if s < 60:
        return f"{s:.1f} s"
    m, sec = divmod(round(s), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{sec:02d}s" if h else f"{m}m{sec:02d}s"


# --------------------------------------------------------------------------- machine
def machine_info() -> dict[str, Any]:
    """CPU model, cores, memory, OS, Python of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("MemTotal:"):
                mem = round(int(line.split()[1]) * 1024 / GIB, 1)
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_GiB": mem,
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "host": platform.node(),
    }


# --------------------------------------------------------------------------- pipeline
@dataclass
class Options:
    """Resolved command-line options."""

    study: Path
    study_label: str
    calibrated: bool | None
    scale: float
    seed: int | None
    threads: int
    workers: int | None
    work: Path
    results: Path
    specimen: Path | None
    until: str
    fresh: bool
    heartbeat: float
    command: str


class Pipeline:
    """The four stages over one work folder, with ``pipeline.json`` as the record."""

    def __init__(self, opt: Options) -> None:
        self.opt = opt
        self.work = opt.work
        self.state_path = self.work / "pipeline.json"
        self.specimen = opt.specimen if opt.specimen is not None else self.work / "specimen.zarr"
        self.run_store = self.work / "run.zarr"
        self.report_dir = self.work / "report"
        self.state: dict[str, Any] = {}

    # ---------------------------------------------------------------- bookkeeping
    def say(self, msg: str) -> None:
        print(f"[paper_scale] {msg}", file=sys.stderr, flush=True)

    def identity(self) -> dict[str, Any]:
        opt = self.opt
        return {
            "study": str(opt.study.resolve()),
            "study_sha256": hashlib.sha256(opt.study.read_bytes()).hexdigest(),
            "scale": opt.scale,
            "seed": opt.seed,
            "specimen": str(opt.specimen) if opt.specimen else None,
        }

    def load_state(self) -> None:
        ident = self.identity()
        if self.opt.fresh and self.work.exists():
            self.say(f"--fresh: removing {self.work}")
            shutil.rmtree(self.work)
        if self.state_path.exists():
            try:
                state = json.loads(self.state_path.read_text(encoding="utf-8"))
            except ValueError as err:
                raise PipelineError(f"{self.state_path}: not readable JSON ({err})") from None
            old = state.get("identity", {})
            if old != ident:
                diff = sorted(k for k in ident if old.get(k) != ident[k])
                raise PipelineError(
                    f"{self.work}: holds a pipeline with other {', '.join(diff)}; use --fresh "
                    "to start it again or another --work folder"
                )
            self.state = state
            done = [s for s in STAGES if self.stage(s).get("done")]
            self.say(f"resuming in {self.work} (finished: {', '.join(done) or 'none'})")
        else:
            self.work.mkdir(parents=True, exist_ok=True)
            self.state = {"version": STATE_VERSION, "identity": ident, "stages": {}}
            self.state["command"] = self.opt.command
            self.save()

    def stage(self, name: str) -> dict[str, Any]:
        return self.state.setdefault("stages", {}).setdefault(
            name, {"done": False, "seconds": 0.0, "peak_bytes": 0, "attempts": 0}
        )

    def save(self) -> None:
        tmp = self.state_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.state, indent=2) + "\n", encoding="utf-8")
        tmp.replace(self.state_path)

    def cli(self, *args: str | Path) -> list[str]:
        return [sys.executable, "-m", "mcsflow.cli", *map(str, args)]

    def execute(self, name: str, cmd: list[str]) -> dict[str, Any]:
        """Run one attempt of stage ``name``; record it; raise SystemExit on failure."""
        st = self.stage(name)
        st["attempts"] += 1
        self.say(f"{name}: {' '.join(cmd[3:])}")
        detail = RunProgress(self.run_store, time.time()) if name == "run" else None
        res = run_child(cmd, name, self.say, self.opt.heartbeat, detail)
        st["seconds"] += res.seconds
        st["peak_bytes"] = max(st["peak_bytes"], res.peak_bytes)
        st.setdefault("load_start", []).append(round(res.load[0], 2))
        st.setdefault("load_end", []).append(round(os.getloadavg()[0], 2))
        if res.code == 0:
            st["done"] = True
            st["finished_utc"] = datetime.now(UTC).isoformat(timespec="seconds")
            st["summary"] = _last_json(res.stdout)
            self.save()
            self.say(
                f"{name}: done in {_hms(res.seconds)} (stage total {_hms(st['seconds'])}), "
                f"peak memory {st['peak_bytes'] / GIB:.2f} GiB"
            )
            return st
        self.save()
        if res.code == EXIT_INTERRUPTED:
            self.say(
                f"{name}: interrupted after {_hms(res.seconds)}; run the same command to resume"
            )
        else:
            self.say(f"{name}: failed (exit {res.code}); fix the cause and run the same command")
        raise SystemExit(res.code)

    # ---------------------------------------------------------------- stages
    def do_generate(self) -> None:
        st = self.stage("generate")
        if self.opt.specimen is not None:
            if not store_complete(self.specimen):
                raise PipelineError(f"--specimen {self.specimen}: not a complete specimen store")
            if not st.get("done"):
                st.update(done=True, reused=str(self.specimen), summary={})
                self.save()
            self.say(f"generate: reusing {self.specimen}")
            return
        if st.get("done") and store_complete(self.specimen):
            self.say(f"generate: finished earlier ({_hms(st['seconds'])}), skipped")
            return
        st["done"] = False
        args: list[str | Path] = ["generate", self.opt.study, "--out", self.specimen]
        args += ["--scale", str(self.opt.scale), "--json"]
        if self.opt.seed is not None:
            args += ["--seed", str(self.opt.seed)]
        self.execute("generate", self.cli(*args))

    def do_run(self) -> None:
        st = self.stage("run")
        if st.get("done") and store_complete(self.run_store):
            self.say(f"run: finished earlier ({_hms(st['seconds'])}), skipped")
            return
        if store_complete(self.run_store):  # finished, but the record was lost
            self.say(f"run: {self.run_store} is complete; keeping it (its wall time is unknown)")
            st.update(done=True, summary=st.get("summary", {}), time_unknown=True)
            self.save()
            return
        st["done"] = False
        common: list[str | Path] = ["--threads", str(self.opt.threads), "--json"]
        if self.run_store.exists():
            self.say(f"run: {self.run_store} is unfinished: resuming from its last checkpoint")
            args: list[str | Path] = ["run", self.opt.study, "--out", self.run_store, "--resume"]
            try:
                self.execute("run", self.cli(*args, *common))
                return
            except SystemExit as stop:
                if stop.code != EXIT_BAD_INPUT:
                    raise
                self.say("run: cannot resume (see above); starting the run again")
        args = ["run", self.opt.study, "--out", self.run_store, "--specimen", self.specimen]
        args += ["--scale", str(self.opt.scale), "--overwrite"]
        if self.opt.seed is not None:
            args += ["--seed", str(self.opt.seed)]
        self.execute("run", self.cli(*args, *common))
        for later in ("analyse", "report"):  # a new run store invalidates what was made from it
            self.stage(later)["done"] = False
        self.save()

    def do_analyse(self) -> None:
        st = self.stage("analyse")
        if st.get("done") and (self.run_store / "events" / "zarr.json").is_file():
            self.say(f"analyse: finished earlier ({_hms(st['seconds'])}), skipped")
            return
        st["done"] = False
        args: list[str | Path] = ["analyse", self.run_store, "--json"]
        if self.opt.workers is not None:
            args += ["--workers", str(self.opt.workers)]
        self.execute("analyse", self.cli(*args))
        self.stage("report")["done"] = False
        self.save()

    def do_report(self) -> None:
        st = self.stage("report")
        if st.get("done") and (self.report_dir / "summary.json").is_file():
            self.say(f"report: finished earlier ({_hms(st['seconds'])}), skipped")
            return
        st["done"] = False
        args = ["report", self.run_store, "--out", self.report_dir, "--json"]
        self.execute("report", self.cli(*args))

    def run_all(self) -> bool:
        """Every stage up to ``--until``; True when the report stage has finished."""
        self.load_state()
        self.say(f"study {self.opt.study_label}; scale {self.opt.scale:g}; work folder {self.work}")
        steps = {"generate": self.do_generate, "run": self.do_run}
        steps |= {"analyse": self.do_analyse, "report": self.do_report}
        for k, name in enumerate(STAGES):
            self.say(f"stage {k + 1}/4: {name}")
            steps[name]()
            if name == self.opt.until:
                break
        return bool(self.stage("report").get("done"))

    # ---------------------------------------------------------------- results
    def timings(self) -> dict[str, float]:
        out = {s: round(float(self.stage(s).get("seconds", 0.0)), 2) for s in STAGES}
        out["total"] = round(sum(out[s] for s in STAGES), 2)
        return out

    def write_results(self) -> tuple[Path, Path]:
        """The summary JSON, the figures and the Markdown in ``--results``."""
        summary = json.loads((self.report_dir / "summary.json").read_text(encoding="utf-8"))
        res = self.opt.results
        res.mkdir(parents=True, exist_ok=True)
        fig_dir = res / "typical_conditions_figures"
        if fig_dir.exists():
            shutil.rmtree(fig_dir)
        fig_dir.mkdir()
        for name in summary.get("figures", []):
            src = self.report_dir / name
            if src.is_file():
                shutil.copy2(src, fig_dir / name)
        peaks = {s: round(self.stage(s).get("peak_bytes", 0) / GIB, 3) for s in STAGES}
        out: dict[str, Any] = {k: summary.get(k) for k in REPORT_KEYS}
        out["timings"] = self.timings()
        out["peak_memory_GiB"] = max(peaks.values())
        out["peak_memory_GiB_by_stage"] = peaks
        out["pipeline"] = {
            "study": _rel(self.opt.study),
            "calibrated": self.opt.calibrated,
            "scale": self.opt.scale,
            "seed": self.opt.seed if self.opt.seed is not None else _study_seed(self.opt.study),
            "threads": self.opt.threads,
            "attempts": {s: self.stage(s).get("attempts", 0) for s in STAGES},
            "load_average": {
                s: {
                    "start": self.stage(s).get("load_start", []),
                    "end": self.stage(s).get("load_end", []),
                }
                for s in STAGES
            },
            "run": self.stage("run").get("summary", {}),
            "generate": self.stage("generate").get("summary", {}),
            "analyse": self.stage("analyse").get("summary", {}),
            "store_MiB": round(dir_bytes(self.run_store) / 1024**2, 1),
            "specimen_store_MiB": round(dir_bytes(self.specimen) / 1024**2, 1),
            "finished_utc": self.stage("report").get("finished_utc"),
            "command": self.opt.command,
        }
        out["machine"] = machine_info()
        json_path = res / "typical_conditions_summary.json"
        json_path.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
        md_path = res / "typical_conditions.md"
        md_path.write_text(self.markdown(summary, out), encoding="utf-8")
        return md_path, json_path

    def markdown(self, summary: dict[str, Any], out: dict[str, Any]) -> str:
        from mcsflow.plotting.report_markdown import report_markdown

        p = out["pipeline"]
        t = out["timings"]
        peaks = out["peak_memory_GiB_by_stage"]
        m = out["machine"]
        cal = {True: "calibrated", False: "**uncalibrated**", None: "given with --study"}
        lines = [
            f"# The paper's typical conditions at scale {self.opt.scale:g}",
            "",
            f"Study `{p['study']}` ({cal[p['calibrated']]}), scale {self.opt.scale:g}, seed "
            f"{p['seed']}, engine threads {p['threads']}; finished {p['finished_utc']}. Made by "
            f"`{self._made_by()}` (this file is generated: every number below was measured by "
            "the pipeline).",
            "",
            "## Pipeline",
            "",
            "| stage | wall time | peak memory | load average (start → end) | attempts | result |",
            "|---|---|---|---|---|---|",
        ]
        for s in STAGES:
            la = p["load_average"][s]
            loads = ", ".join(
                f"{a:.1f} → {b:.1f}" for a, b in zip(la["start"], la["end"], strict=False)
            )
            lines.append(
                f"| {s} | {_hms(t[s])} | {peaks[s]:.2f} GiB | {loads or '-'} | "
                f"{p['attempts'][s]} | {self._stage_result(s, p)} |"
            )
        lines += [
            f"| **total** | **{_hms(t['total'])}** | **{out['peak_memory_GiB']:.2f} GiB** | | | |",
            "",
            f"Run store {p['store_MiB']:.1f} MiB, specimen store "
            f"{p['specimen_store_MiB']:.1f} MiB. "
            f"Machine: {m['cpu']}, {m['cores']} cores, {m['memory_GiB']} GiB, {m['os']}, "
            f"Python {m['python']}. The machine is shared: wall times carry its load (above) "
            "and are not a quiet-machine benchmark. Peak memory: largest resident set of the "
            "stage's processes (summed over its child processes).",
            "",
            "## Where it differs from the paper",
            "",
            *self._differences(summary),
            "",
        ]
        body = report_markdown(
            summary,
            figure_dir="typical_conditions_figures",
            title="The report",
            level=2,
        )
        return "\n".join(lines) + "\n" + body

    def _made_by(self) -> str:
        first = str(self.state.get("command") or self.opt.command)
        if first == self.opt.command:
            return first
        return f"{first}`, results written again by `{self.opt.command}"

    def _stage_result(self, stage: str, p: dict[str, Any]) -> str:
        s = p.get(stage) or {}
        if stage == "generate":
            if self.stage("generate").get("reused"):
                return f"reused `{_rel(self.specimen)}`"
            if not s:
                return "-"
            return (
                f"{s.get('sand_discs')} sand discs, {s.get('calcite_seeds')} calcite seeds, "
                f"porosity {s.get('porosity', float('nan')):.4f}"
            )
        if stage == "run":
            if not s:
                return "-"
            return (
                f"{s.get('steps')} steps, {s.get('cracks')} cracks, stopped by "
                f"{s.get('stopped_by')}"
            )
        if stage == "analyse":
            return f"{s.get('n_events')} events from {s.get('n_cracks')} cracks" if s else "-"
        return "figures, summary.json, report.md"

    def _differences(self, s: dict[str, Any]) -> list[str]:
        from mcsflow.analysis import reference
        from mcsflow.plotting.report_markdown import abs_diff, fixed, fmt, rel_diff

        t = s.get("table3", {})
        t3 = reference.TABLE3
        out = []
        for key, label, run_key, scale, unit in (
            ("peak_stress", "σ_p", "peak_stress", 1e-6, "MPa"),
            ("modulus", "E (secant at 50 % σ_p)", "modulus_secant", 1e-9, "GPa"),
            ("peak_strain", "ε_p", "peak_strain", 1e3, "‰"),
        ):
            out.append(
                f"- {label}: {fmt(t.get(run_key), scale, 3, unit)} against the paper's "
                f"{fmt(t3[key]['numerical'], scale, 3, unit)} (numerical; physical "
                f"{fmt(t3[key]['physical'], scale, 3, unit)}): "
                f"{rel_diff(t.get(run_key), t3[key]['numerical'])}."
            )
        m = s.get("mw")
        pm = reference.MW
        if m:
            centre = 0.5 * (pm["most_likely_low"] + pm["most_likely_high"])
            ml, mh = m.get("mode_low"), m.get("mode_high")
            mode_c = 0.5 * (ml + mh) if ml is not None and mh is not None else None
            out.append(
                f"- Mw range {fixed(m.get('mw_min'))} … {fixed(m.get('mw_max'))} against "
                f"{pm['range_low']} … {pm['range_high']}: the low end differs by "
                f"{abs_diff(m.get('mw_min'), pm['range_low'])}, the high end by "
                f"{abs_diff(m.get('mw_max'), pm['range_high'])} magnitude units."
            )
            out.append(
                f"- Most likely bin {fixed(ml)} … {fixed(mh)} against {pm['most_likely_low']} … "
                f"{pm['most_likely_high']} (centre {abs_diff(mode_c, centre)}); Gaussian μ "
                f"{fixed(m.get('mu'))}, σ {fixed(m.get('sigma'))}, R² {fixed(m.get('r2'), 3)}."
            )
        else:
            out.append("- No AE events: the Mw comparison is missing.")
        g = s.get("crack_growth", {})
        out.append(
            f"- Eq 22: R² {fixed(g.get('r2'), 3)} against the paper's "
            f"{reference.EQ22['r2']}; d = {fmt(g.get('d'), 1, 4)} of this run's steps against "
            f"{reference.EQ22['d']} of PFC's (the steps differ, so d is not comparable)."
        )
        drivers = []
        if self.opt.calibrated is False:
            drivers.append(
                "the study is uncalibrated: Table 2's micro-parameters as printed, not "
                "calibrated to this engine's packing and contact law, so Table 3 is not "
                "expected to match"
            )
        if self.opt.scale < 1:
            drivers.append(
                f"the specimen is {self.opt.scale:g} of the paper's size (same grains, fewer "
                "across the width): a single specimen's peak carries realisation noise of a few "
                "per cent (docs/run.md), and there are fewer events for the Mw statistics."
            )
        if drivers:
            known = "; ".join(d.rstrip(".") for d in drivers)
            out.append(f"- What drives the differences, as far as known: {known}.")
        return out


def _rel(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(HERE.parent))
    except ValueError:
        return str(path)


def _study_seed(path: Path) -> int | None:
    import tomllib

    try:
        return int(tomllib.loads(path.read_text(encoding="utf-8"))["study"]["seed"])
    except (OSError, KeyError, ValueError, TypeError):
        return None


# --------------------------------------------------------------------------- command line
def parse(argv: Sequence[str] | None) -> Options:
    ap = argparse.ArgumentParser(
        prog="paper_scale.py",
        description="The paper's model end to end: generate, run, analyse, report (resumable).",
    )
    ap.add_argument("--scale", type=float, default=1.0, help="geometry scale (default 1)")
    ap.add_argument("--study", type=Path, help="study file (default: calibrated, else typical)")
    ap.add_argument("--seed", type=int, help="override the study's seed")
    ap.add_argument("--threads", type=int, default=2, help="engine threads of the run (2)")
    ap.add_argument("--workers", type=int, help="Dask workers of analyse (default: its own)")
    ap.add_argument("--work", type=Path, help="work folder for the stores and pipeline.json")
    ap.add_argument(
        "--results", type=Path, default=HERE / "results", help="where the results files go"
    )
    ap.add_argument("--specimen", type=Path, help="reuse this specimen store (skip generate)")
    ap.add_argument("--until", choices=STAGES, default="report", help="stop after this stage")
    ap.add_argument("--fresh", action="store_true", help="delete the work folder and start over")
    ap.add_argument(
        "--heartbeat", type=float, default=60.0, help="progress line every S seconds (0: off)"
    )
    a = ap.parse_args(argv)
    if not 0.0 < a.scale <= 1.0:
        raise PipelineError(f"--scale: {a.scale} is outside (0, 1]")
    if a.threads < 1:
        raise PipelineError(f"--threads: {a.threads} must be >= 1")
    if a.study is not None:
        study, calibrated = a.study, None
        label = f"{a.study} (given with --study)"
    elif CALIBRATED.is_file():
        study, calibrated = CALIBRATED, True
        label = f"{_rel(CALIBRATED)} (calibrated)"
    else:
        study, calibrated = UNCALIBRATED, False
        label = f"{_rel(UNCALIBRATED)} (uncalibrated: {CALIBRATED.name} does not exist yet)"
    if not study.is_file():
        raise PipelineError(f"--study {study}: no such file")
    work = a.work if a.work is not None else HERE / "runs" / f"{study.stem}-s{a.scale:g}"
    return Options(
        study=study,
        study_label=label,
        calibrated=calibrated,
        scale=a.scale,
        seed=a.seed,
        threads=a.threads,
        workers=a.workers,
        work=work,
        results=a.results,
        specimen=a.specimen,
        until=a.until,
        fresh=a.fresh,
        heartbeat=a.heartbeat,
        command=shlex.join(["python", "workflows/paper_scale.py", *(argv or sys.argv[1:])]),
    )


def main(argv: Sequence[str] | None = None) -> int:
    if threading.current_thread() is threading.main_thread():
        # Ctrl-C / SIGINT must reach the stages even when the parent started this script with
        # SIGINT ignored (a background job of a non-interactive shell, some test runners)
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        opt = parse(argv)
        pipe = Pipeline(opt)
        finished = pipe.run_all()
    except PipelineError as err:
        print(f"paper_scale.py: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SystemExit as stop:
        return int(stop.code or 0)
    except KeyboardInterrupt:
        print("[paper_scale] interrupted; run the same command to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not finished:
        pipe.say(f"stopped after {opt.until} (--until); run again without it to finish")
        return 0
    md, js = pipe.write_results()
    t = pipe.timings()
    pipe.say(
        f"done: total {_hms(t['total'])} (generate {_hms(t['generate'])}, run {_hms(t['run'])}, "
        f"analyse {_hms(t['analyse'])}, report {_hms(t['report'])}); wrote {md} and {js}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
