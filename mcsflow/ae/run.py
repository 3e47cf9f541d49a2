"""Entry point of the AE stage: rules from the store/study/overrides, compute, write ``events``."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any

import xarray as xr
from pydantic import ValidationError

from mcsflow.ae.catalog import build_catalog
from mcsflow.ae.pipeline import compute_events, serial_map
from mcsflow.ae.store import check_store, write_group_atomic
from mcsflow.config.ae import AEConfig
from mcsflow.config.study import format_validation_error
from mcsflow.errors import ConfigError


def store_ae_section(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``[ae]`` section of the study recorded in the store's root attrs (or ``{}``)."""
    import zarr

    root = zarr.open_group(str(check_store(path)), mode="r", zarr_format=3)
    raw = root.attrs.get("config")
    if raw is None:
        return {}
    try:
        data = json.loads(raw) if isinstance(raw, str) else dict(raw)
    except (TypeError, ValueError):
        return {}
    section = data.get("ae", {}) if isinstance(data, dict) else {}
    return dict(section) if isinstance(section, dict) else {}


def resolve_config(
    path: str | os.PathLike[str],
    base: AEConfig | None = None,
    overrides: dict[str, Any] | None = None,
) -> AEConfig:
    """AE rules: ``overrides`` over ``base`` (a study's section) or over the store's own config."""
    data = base.model_dump() if base is not None else store_ae_section(path)
    data.update({k: v for k, v in (overrides or {}).items() if v is not None})
    try:
        return AEConfig.model_validate(data)
    except ValidationError as err:
        msg = format_validation_error(err, "ae")
        raise ConfigError(msg.replace("ae: ", "ae.", 1)) from None


@dataclass(frozen=True, slots=True)
class AnalyseSummary:
    """What ``mcsflow analyse`` reports."""

    store: str
    n_cracks: int
    n_events: int
    mw_min: float
    mw_max: float
    config: AEConfig


def analyse_run(
    path: str | os.PathLike[str],
    cfg: AEConfig | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    write: bool = True,
) -> xr.Dataset:
    """Build (and by default write) the ``events`` catalog of a run store.

    ``workers=0``: in-process, no Dask; ``workers=N``: a loopback LocalCluster of N processes;
    ``scheduler``: an existing Dask scheduler address; neither: a LocalCluster with one worker
    per core.  The catalog does not depend on this choice.
    """
    cfg = cfg if cfg is not None else resolve_config(path)
    if scheduler is None and workers == 0:
        res = compute_events(path, cfg, serial_map)
    else:
        from mcsflow.ae.parallel import dask_mapper

        with dask_mapper(workers, scheduler) as mapper:
            res = compute_events(path, cfg, mapper)
    ds = build_catalog(res)
    if write:
        write_group_atomic(path, "events", ds)
    return ds


def summarise(path: str | os.PathLike[str], ds: xr.Dataset, cfg: AEConfig) -> AnalyseSummary:
    """Counts and Mw range of a catalog."""
    import numpy as np

    mw = ds["mw"].values
    finite = mw[np.isfinite(mw)]
    return AnalyseSummary(
        store=str(path),
        n_cracks=int(ds.attrs["n_cracks_used"]),
        n_events=int(ds.sizes["event"]),
        mw_min=float(finite.min()) if finite.size else float("nan"),
        mw_max=float(finite.max()) if finite.size else float("nan"),
        config=cfg,
    )
