"""One ensemble member: a complete, analysed run store of one specimen seed (and loading path).

:func:`run_member` is the task a Dask worker runs. It is idempotent: a member whose store is
complete and whose record (``<store>.json``) exists is read back, not run again; a store left
unfinished (worker killed, machine stopped) is resumed from its last checkpoint; a path that is
not a run store yet (killed during genesis) or a store without a checkpoint starts afresh.
Then the AE catalog (``events``) and the section-4 analysis (``analysis``) are written into the
store and the member's record is read from the ``analysis`` group.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from mcsflow.config.study import Study
from mcsflow.errors import InputFileError

#: scalar fields of a member record, in the order of the ensemble dataset
#: (name in the record, variable in the store's ``analysis`` group)
ANALYSIS_FIELDS: tuple[tuple[str, str], ...] = (
    ("peak_stress", "peak_stress"),
    ("modulus", "modulus_secant"),
    ("peak_strain", "peak_strain"),
    ("cracks_tensile", "cracks_tensile"),
    ("cracks_shear", "cracks_shear"),
    ("events", "n_events"),
    ("mw_mu", "gauss_mu"),
    ("mw_sigma", "gauss_sigma"),
    ("b_value", "gr_b"),
)


def record_path(store: Path) -> Path:
    """Where the record of the member with run store ``store`` is kept."""
    return store.with_name(store.name + ".json")


def store_state(store: Path) -> str:
    """``missing``, ``not_store`` (a folder without a readable root), ``running`` or
    ``complete``."""
    from mcsflow.io.readers import root_attrs

    if not store.exists():
        return "missing"
    if not (store / "zarr.json").is_file():
        return "not_store"
    try:
        attrs = root_attrs(store)
    except (OSError, ValueError, InputFileError):
        return "not_store"
    if "mcsflow_schema_version" not in attrs:
        return "not_store"
    return "complete" if attrs.get("complete") is True else "running"


def _comparable(config: dict[str, Any]) -> dict[str, Any]:
    """A study dict without what does not change the result (folder, thread count)."""
    out = {k: v for k, v in config.items() if k != "base_dir"}
    out["engine"] = {k: v for k, v in out.get("engine", {}).items() if k != "threads"}
    return out


def same_study(store: Path, study: Study, seed: int) -> bool:
    """Whether the run store was made by ``study`` with ``study.seed = seed``."""
    from mcsflow.io import run_config

    try:
        stored = run_config(store)
    except (OSError, KeyError, ValueError):
        return False
    want = study.with_overrides(**{"study.seed": int(seed)}).model_dump(mode="json")
    return _comparable(stored) == _comparable(want)


def read_record(
    store: Path, study: Study | None = None, seed: int | None = None
) -> dict[str, Any] | None:
    """The record of a finished member, or ``None`` if it has to be (re)run.

    With ``study`` and ``seed`` the store must also have been made by that study (else the
    member is stale: ``None``).
    """
    rec = record_path(store)
    if not rec.is_file() or store_state(store) != "complete":
        return None
    if study is not None and seed is not None and not same_study(store, study, seed):
        return None
    try:
        data = json.loads(rec.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("status") == "ok" else None


def _simulate(study: Study, store: Path, threads: int) -> str:
    """Bring the run store to ``complete``; returns how (``started``, ``resumed``, ``done``)."""
    from mcsflow.runner import config_from_store, resume_run, start_run

    state = store_state(store)
    if state == "complete":
        return "done"
    if state == "running":
        stored = config_from_store(store).with_overrides(**{"engine.threads": threads})
        try:
            job = resume_run(stored, store)
            how = "resumed"
        except InputFileError:  # no checkpoint yet: nothing worth keeping
            job = start_run(study, store, overwrite=True)
            how = "started"
    else:
        if state == "not_store":
            shutil.rmtree(store)
        job = start_run(study, store)
        how = "started"
    job.run()
    return how


def _analyse(store: Path, threads: int = 1) -> dict[str, Any]:
    """AE catalog + section-4 analysis written into the store; the record's numbers.

    The dask arrays of the analysis are computed in this process, on ``threads`` local
    threads. Inside a Dask worker the default scheduler would be the cluster itself: the member
    would wait for its own small tasks behind the next member, which has taken the worker's
    slot meanwhile (measured: a scale-1 member's record was held back for the whole next run).
    """
    import dask

    from mcsflow.ae.run import analyse_run
    from mcsflow.analysis.run_analysis import analyse_store, write_analysis
    from mcsflow.io import open_group

    with dask.config.set(scheduler="threads", num_workers=threads):
        analyse_run(store, workers=0)
        write_analysis(analyse_store(store))
        ds = open_group(store, "analysis").load()
        hist = open_group(store, "history")[["strain", "stress"]].load()
    out: dict[str, Any] = {}
    for name, var in ANALYSIS_FIELDS:
        v = ds[var].values.item() if var in ds else math.nan
        out[name] = int(v) if isinstance(v, int | np.integer) else float(v)
    out["curve_strain"] = hist["strain"].values.astype(float).tolist()
    out["curve_stress"] = hist["stress"].values.astype(float).tolist()
    return out


def run_member(study: Study, seed: int, store: str | Path, threads: int = 1) -> dict[str, Any]:
    """Run (or finish, or read back) the member of ``seed``; returns its record.

    ``study`` is the ensemble's study on the member's loading path (``study.perturbation``);
    the member is that study with ``study.seed = seed`` and ``engine.threads = threads``.
    Errors propagate (the ensemble retries and reports them).
    """
    store = Path(store)
    done = read_record(store, study, seed)
    if done is not None:
        return done | {"reused": True}
    t0 = time.perf_counter()
    if store_state(store) != "missing" and not same_study(store, study, seed):
        shutil.rmtree(store)  # made by another study (stale): start again
        record_path(store).unlink(missing_ok=True)
    study = study.with_overrides(**{"study.seed": int(seed), "engine.threads": int(threads)})
    store.parent.mkdir(parents=True, exist_ok=True)
    how = _simulate(study, store, threads)
    record: dict[str, Any] = {"seed": int(seed), "path": int(study.study.perturbation)}
    record |= {"store": str(store), "status": "ok"}
    record |= _analyse(store, threads)
    record["wall_time"] = time.perf_counter() - t0
    record["how"] = how
    tmp = record_path(store).with_suffix(".tmp")
    tmp.write_text(json.dumps(record), encoding="utf-8")
    tmp.replace(record_path(store))
    return record | {"reused": False}
