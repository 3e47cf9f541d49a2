"""A uniaxial compression run composed of its parts (HOOMD style): specimen → engine →
loading protocol → run-store writer, advanced in blocks until the stop rule fires.

Order of work per block (Python runs once per block, the engine once per compiled call):
1. ``n`` steps up to the next history sample (``output.history_every`` steps), the platens
   driven by the loading protocol's speed ramp;
2. drain the cracks whose AE window has passed and their tap rows → ``cracks``, ``ae_taps``,
   and the body-tap rows written so far → ``ae_body_taps``;
3. probe → one ``history`` row; monitoring strains crossed → ``snapshots/<A..E>``; a new
   stress maximum → the ``peak`` snapshot is refreshed (kept in memory, written at checkpoints
   and at the end);
4. the stop rule (post-peak fraction or strain limit);
5. every ``output.checkpoint_every`` steps: checkpoint (engine state + writers' marks + the
   run layer's own state), so ``--resume`` continues bit for bit.

This module composes every layer, so only the CLI and workflows import it.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numba
import numpy as np

from mcsflow.ae.pipeline import TAP_RULE_KEYS
from mcsflow.config.study import Study
from mcsflow.engine import Simulation
from mcsflow.engine.diagnostics import ContactSource, contacts_table
from mcsflow.errors import InputFileError, RunError
from mcsflow.io import RunStore
from mcsflow.loading.checks import (
    bond_source_radii,
    bond_window_steps,
    check_ae_window,
    required_window_steps,
    set_timestep,
)
from mcsflow.loading.rules import MonitoringPoints, StopRule
from mcsflow.loading.uniaxial import Probe, UniaxialTest
from mcsflow.materials import MaterialTable, table_from_config

if TYPE_CHECKING:
    from mcsflow.specimen.build import Specimen

# vessel wall ids as the specimen builder lays them (left, right, bottom, top)
WALL_LEFT, WALL_RIGHT, WALL_BOTTOM, WALL_TOP = 0, 1, 2, 3


@dataclass(frozen=True, slots=True)
class RunSummary:
    """End-of-run numbers (the ``--json`` line of ``mcsflow run``)."""

    peak_stress_Pa: float
    peak_strain: float
    cracks: int
    cracks_tensile: int
    cracks_shear: int
    steps: int
    seconds: float
    stopped_by: str

    def as_dict(self) -> dict[str, Any]:
        """Plain dict in the documented key order."""
        return {k: getattr(self, k) for k in self.__slots__}  # type: ignore[attr-defined]

    def paragraph(self) -> str:
        """A one-paragraph human summary."""
        return (
            f"Peak stress {self.peak_stress_Pa / 1e6:.3f} MPa at axial strain "
            f"{self.peak_strain * 1e3:.3f} per mille; {self.cracks} cracks "
            f"({self.cracks_tensile} tensile, {self.cracks_shear} shear) in {self.steps} steps; "
            f"stopped by {self.stopped_by.replace('_', ' ')}; wall time {self.seconds:.1f} s."
        )


HOLD_ENV = "MCSFLOW_HOLD"
"""Synchronisation hook for tests: ``STEP[,STEP...]:PATH``. At the first history sample at or
after each listed step (its row appended, before the checkpoint or flush of that sample) the run
writes PATH, holding the step, and waits until PATH is removed. A test can then kill, interrupt or
read the run at a known step however slow the machine is. Unset: no effect."""


class _Hold:
    """The :data:`HOLD_ENV` hook (parsed once per run)."""

    def __init__(self, spec: str | None) -> None:
        self.steps: list[int] = []
        self.path: Path | None = None
        if spec:
            steps, _, path = spec.partition(":")
            self.steps = sorted(int(s) for s in steps.split(",") if s.strip())
            self.path = Path(path)

    def __call__(self, step: int) -> None:
        if self.path is None or not self.steps or step < self.steps[0]:
            return
        while self.steps and self.steps[0] <= step:
            self.steps.pop(0)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(str(step), encoding="utf-8")
        os.replace(tmp, self.path)
        while self.path.exists():
            time.sleep(0.01)


Progress = Callable[[Probe, float], None]
"""Called after every history sample with the probe and the steps/s of the last block."""


class Store(Protocol):
    """What :class:`CompressionRun` needs of a store (:class:`mcsflow.io.RunStore`; the
    benchmark hands in a null store to time the run without streaming)."""

    @property
    def history(self) -> Any: ...
    @property
    def cracks(self) -> Any: ...
    @property
    def ae_taps(self) -> Any: ...
    @property
    def ae_body_taps(self) -> Any: ...
    def write_snapshot(self, point: str, **kwargs: Any) -> None: ...
    def checkpoint(
        self, step: int, engine_state: dict[str, np.ndarray], extra: dict[str, Any]
    ) -> Any: ...
    def close(self, *, complete: bool = False) -> None: ...


def snapshot_arrays(sim: Simulation) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Disc and contact columns of a ``snapshots/<point>`` group (registry dtypes).

    Contact forces are on body ``i``, as the registry says and as ``Simulation.contacts()``
    reports them.
    """
    discs, source = capture_snapshot(sim)
    return discs, snapshot_contacts(source)


def capture_snapshot(sim: Simulation) -> tuple[dict[str, np.ndarray], ContactSource]:
    """Copies of the disc columns and of the arrays the contacts table is built from: a
    snapshot frozen now and tabulated later (the peak is refreshed at every new stress maximum,
    which is most history samples before it; building the table each time cost 8-13 % of a
    scale-0.3 run's loading, copying its inputs a fraction of that)."""
    s = sim.state
    discs = {
        "x": s.x.copy(),
        "y": s.y.copy(),
        "r": s.radius.copy(),
        "rotation": s.theta.copy(),
        "clump": s.clump.astype(np.int64),
        "vx": s.vx.copy(),
        "vy": s.vy.copy(),
        "omega": s.omega.copy(),
    }
    return discs, sim.contact_source(copy=True)


def snapshot_contacts(source: ContactSource) -> dict[str, np.ndarray]:
    """The contact columns of a snapshot from a frozen :class:`ContactSource`."""
    contacts = contacts_table(source)
    contacts["i"] = contacts["i"].astype(np.int64)
    contacts["j"] = contacts["j"].astype(np.int64)
    contacts["bonded"] = contacts["bonded"].astype(np.int8)
    return contacts


@contextlib.contextmanager
def numba_threads(threads: int) -> Iterator[None]:
    """Run the block with ``threads`` numba threads (0: leave numba's setting)."""
    if threads <= 0:
        yield
        return
    old = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        yield
    finally:
        numba.set_num_threads(old)


class CompressionRun:
    """One uniaxial compression run writing into one run store."""

    def __init__(
        self,
        study: Study,
        store: Store,
        sim: Simulation,
        test: UniaxialTest,
        *,
        seed: int,
    ) -> None:
        # the arguments kept as attributes, as UniaxialTest keeps its own: alike in shape only
        self.study = study
        self.store = store
        self.sim = sim
        self.test = test
        self.seed = seed
        out = study.output
        self.every = out.history_every
        self.ckpt_every = max(self.every, (out.checkpoint_every // self.every) * self.every)
        lc = study.loading
        self.rule = StopRule(lc.stop_fraction, lc.strain_limit, lc.stop_min_strain)
        self.monitor = MonitoringPoints(study.loading.monitoring_strains)
        self.peak_snapshot: tuple[Any, ...] | None = None
        self.peak_written = -1
        self.interrupted = False
        self.flush_seconds = out.live_flush_seconds
        self._last_flush = time.monotonic()
        self._hold = _Hold(os.environ.get(HOLD_ENV))

    # -------------------------------------------------------------- persistence
    def _extra(self) -> dict[str, Any]:
        r = self.rule
        return {
            "loading": self.test.state(),
            "rule": [r.peak_stress, r.peak_strain, r.peak_step, r.reason],
            "monitor_done": self.monitor.done,
            "peak_written": self.peak_written,
        }

    def restore(self, extra: dict[str, Any]) -> None:
        """Restore the run layer's state from a checkpoint's ``extra``."""
        self.test.restore(extra["loading"])
        ps, pe, pstep, reason = extra["rule"]
        self.rule.peak_stress, self.rule.peak_strain = float(ps), float(pe)
        self.rule.peak_step, self.rule.reason = int(pstep), reason
        self.monitor.restore(int(extra["monitor_done"]))
        self.peak_written = int(extra["peak_written"])

    def _write_peak(self) -> None:
        if self.peak_snapshot is None or self.peak_written == self.peak_snapshot[0].step:
            return
        probe, discs, source = self.peak_snapshot
        self._snapshot("peak", probe, discs, snapshot_contacts(source))
        self.peak_written = probe.step

    def _snapshot(self, point: str, p: Probe, discs: Any = None, contacts: Any = None) -> None:
        if discs is None:
            discs, contacts = snapshot_arrays(self.sim)
        self.store.write_snapshot(
            point,
            discs=discs,
            contacts=contacts,
            step=p.step,
            time=p.time,
            strain=p.strain,
            stress=p.stress,
        )

    def _drain(self, final: bool = False) -> None:
        cracks = self.sim.drain_cracks(final=final)
        taps = self.sim.drain_taps(final=final)
        body = self.sim.drain_body_taps(final=final)
        if cracks["step"].size:
            self.store.cracks.append(cracks)
        if taps["crack"].size:
            self.store.ae_taps.append(taps)
        if body["step"].size:
            self.store.ae_body_taps.append(body)

    def checkpoint(self) -> None:
        """Drain, refresh the peak snapshot and save a checkpoint at the current step."""
        self._drain()
        self._write_peak()
        self.store.checkpoint(self.sim.step, self.sim.get_state(), extra=self._extra())
        self._last_flush = time.monotonic()

    def _live_flush(self) -> None:
        """Make the history rows visible to live readers every ``live_flush_seconds``.

        Only the store's commit moves; the rows (and so a resumed run) are the same."""
        now = time.monotonic()
        if now - self._last_flush >= self.flush_seconds:
            self.store.history.flush(partial=True)
            self._last_flush = now

    # ------------------------------------------------------------------- loop
    def run(self, progress: Progress | None = None) -> RunSummary:
        """Advance until the stop rule fires; returns the summary (store closed complete).

        SIGINT (Ctrl-C) is answered at the next history sample: checkpoint, close the store
        resumable, raise :class:`KeyboardInterrupt`. Off the main thread (a Dask worker's task)
        no handler is installed: Python allows signal handlers in the main thread only.
        """
        t0 = time.perf_counter()
        sim = self.sim
        main = threading.current_thread() is threading.main_thread()
        old = signal.getsignal(signal.SIGINT) if main else None
        if main:
            signal.signal(signal.SIGINT, self._on_sigint)
        try:
            with numba_threads(self.study.engine.threads):
                reason = self._loop(progress)
        finally:
            if main:
                signal.signal(signal.SIGINT, old)
        nt, ns = sim.crack_counts()
        return RunSummary(
            peak_stress_Pa=float(self.rule.peak_stress),
            peak_strain=float(self.rule.peak_strain),
            cracks=nt + ns,
            cracks_tensile=nt,
            cracks_shear=ns,
            steps=sim.step,
            seconds=time.perf_counter() - t0,
            stopped_by=reason,
        )

    def _loop(self, progress: Progress | None) -> str:
        sim = self.sim
        reason = self.rule.reason
        while reason is None:
            tb = time.perf_counter()
            n = self.every - sim.step % self.every
            self.test.advance(n)  # platens driven by the ramp (a function of the step alone)
            rate = n / max(time.perf_counter() - tb, 1e-9)
            self._drain()
            p = self.test.probe()
            self.store.history.append(p.row())
            for point in self.monitor.due(p.strain):
                self._snapshot(point, p)
            before = self.rule.peak_step
            reason = self.rule.update(p.step, p.strain, p.stress)
            if self.rule.peak_step != before:
                self.peak_snapshot = (p, *capture_snapshot(sim))
            if progress is not None:
                progress(p, rate)
            if reason is not None:
                break
            self._hold(p.step)
            stop = self.interrupted  # read once: a SIGINT from here on waits for the next sample
            if sim.step % self.ckpt_every == 0 or stop:
                self.checkpoint()
            else:
                self._live_flush()
            if stop:
                self.store.close(complete=False)
                raise KeyboardInterrupt
        self._drain(final=True)
        self._write_peak()
        self._snapshot("final", self.test.probe())
        self.store.close(complete=True)
        return reason

    def _on_sigint(self, signum: int, frame: Any) -> None:
        self.interrupted = True


@dataclass(slots=True)
class Prepared:
    """A specimen turned into a simulation whose Δt and W_max passed the checks."""

    specimen: Specimen
    sim: Simulation
    window_need: int


def prepare(
    study: Study,
    *,
    specimen: Path | None = None,
    seed: int,
    log: Callable[[str], None] = lambda s: None,
) -> Prepared:
    """Load or generate the specimen, build the simulation, set Δt and check W_max.

    Raises :class:`ConfigError` (one line) for a time step above the critical step or a W_max
    shorter than the AE window rule needs; nothing is written.
    """
    from mcsflow.specimen.build import build_simulation, build_specimen, load_specimen
    from mcsflow.specimen.perturb import perturb_specimen

    with numba_threads(study.engine.threads):
        if specimen is not None:
            log(f"loading specimen {specimen}")
            spec = load_specimen(specimen)
        else:
            log(f"generating the specimen (scale {study.geometry.scale:g}, seed {seed})")
            spec = build_specimen(study, seed=seed, log=log)
        info = study.study
        moved = perturb_specimen(spec, seed, info.perturbation, info.perturbation_size)
        if moved is not None:
            log(f"path {moved.path}: disc {moved.disc} moved by ({moved.dx:.3g}, {moved.dy:.3g}) m")
        sim = build_simulation(spec, study)
        set_timestep(study.engine, sim)
    table = table_from_config(study.materials, study.base_dir)
    wmax = study.output.ae_window_max
    if wmax == 0:  # sized from the [ae] rules (docs/ae.md "W_max")
        wmax = math.ceil(study.ae.window_max_factor * required_window_steps(study.ae, sim, table))
        wmax = max(wmax, 1)
    need = check_ae_window(wmax, study.ae, sim, table)
    sim.set_window_max(wmax)
    set_tap_rule(study, sim, table)
    return Prepared(spec, sim, need)


def set_tap_rule(study: Study, sim: Simulation, table: MaterialTable) -> None:
    """``output.ae_taps`` on ``sim``: the per-bond crack windows d of the ``[ae]`` rule, tap
    steps ceil(``output.ae_tap_margin`` × d) and source radii (docs/ae.md "How long a body is
    tapped")."""
    if study.output.ae_taps == "window_max":
        sim.set_tap_rule("window_max")
        return
    dur = bond_window_steps(study.ae, sim, table)
    tap = np.ceil(study.output.ae_tap_margin * dur * (1.0 - 1e-12)).astype(np.int64)
    sim.set_tap_rule(
        "event",
        durations=dur,
        tap_steps=np.maximum(tap, dur),
        radii=bond_source_radii(sim),
        cluster=study.ae.cluster,
        cluster_radii=study.ae.cluster_radii,
    )


def tap_attrs(study: Study) -> dict[str, object]:
    """``ae_taps`` attrs that say how long the body taps ran (docs/store-layout.md)."""
    out: dict[str, object] = {"tap_rule": study.output.ae_taps}
    if study.output.ae_taps == "event":
        ae = study.ae
        out.update(
            tap_margin=float(study.output.ae_tap_margin),
            tap_ae=json.dumps({k: getattr(ae, k) for k in TAP_RULE_KEYS}),
        )
    return out


def _uniaxial(study: Study, sim: Simulation) -> UniaxialTest:
    return UniaxialTest(
        sim, study.loading, bottom=WALL_BOTTOM, top=WALL_TOP, sides=(WALL_LEFT, WALL_RIGHT)
    )


def start_run(
    study: Study,
    out: Path,
    *,
    specimen: Path | None = None,
    seed: int | None = None,
    overwrite: bool = False,
    log: Callable[[str], None] = lambda s: None,
) -> CompressionRun:
    """Check the inputs, build (or load) the specimen, create the store, relax, checkpoint.

    Every check (existing ``out``, time step, W_max) runs before the store is created. The
    first checkpoint is taken right after the relaxation, so ``--resume`` works from then on;
    a Ctrl-C before it removes the new store again (it holds nothing worth resuming).
    """
    seed = study.study.seed if seed is None else seed
    if out.exists() and not overwrite:
        raise InputFileError(f"{out}: exists; use --resume to continue it or --overwrite")
    prep = prepare(study, specimen=specimen, seed=seed, log=log)
    sim = prep.sim
    store = RunStore.create(
        out,
        config_json=study.to_json(),
        seed=seed,
        attrs={"scale": study.geometry.scale, "threads": study.engine.threads},
        overwrite=overwrite,
        chunk_rows=study.output.chunk_rows,
    )
    try:
        store.write_group("specimen", prep.specimen.to_dataset())
        store.set_group_attrs(
            "ae_taps", window_max=sim.window_max, timestep=sim.dt, **tap_attrs(study)
        )
        store.set_group_attrs("cracks", timestep=sim.dt)
        test = _uniaxial(study, sim)
        log(f"relaxing {test.relax_steps} steps without side walls (dt = {sim.dt:.3g} s)")
        with numba_threads(study.engine.threads):
            test.prepare()
        job = CompressionRun(study, store, sim, test, seed=seed)
        job.checkpoint()
    except BaseException:
        with contextlib.suppress(Exception):
            store.close()
        shutil.rmtree(out, ignore_errors=True)
        raise
    return job


def resume_run(
    study: Study, out: Path, log: Callable[[str], None] = lambda s: None
) -> CompressionRun:
    """Reopen an unfinished store, trim it to its last checkpoint and restore every layer."""
    store = RunStore.open_for_resume(out)
    ck = store.load_checkpoint()
    if ck is None:
        raise InputFileError(f"{out}: no checkpoint to resume from; start again with --overwrite")
    table = table_from_config(study.materials, study.base_dir)
    sim = Simulation.from_state(ck.state, table, threads=study.engine.threads)
    seed = int(study.study.seed)
    run = CompressionRun(study, store, sim, _uniaxial(study, sim), seed=seed)
    run.restore(ck.extra)
    log(f"resuming {out} at step {ck.step}")
    return run


def config_from_store(path: Path) -> Study:
    """The study a run store was started with (root attr ``config``)."""
    from mcsflow.config.study import study_from_dict
    from mcsflow.io import run_config

    try:
        data = run_config(path)
    except (OSError, KeyError, ValueError) as err:
        raise InputFileError(f"{path}: cannot read the run's config ({err})") from None
    return study_from_dict(data, source=f"{path} (stored config)")


__all__ = [
    "CompressionRun",
    "Prepared",
    "RunError",
    "RunSummary",
    "config_from_store",
    "prepare",
    "resume_run",
    "snapshot_arrays",
    "start_run",
]
