"""A member's analysis runs in its own process, whatever Dask scheduler is the default.

Inside a Dask worker the default scheduler is the cluster: a member that sent its analysis
there waited behind the next member, which had taken the worker's only slot."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import dask
import pytest

from mcsflow.calibrate.member import _analyse
from mcsflow.io import list_groups
from tests.run.conftest import Reference


def _cluster_get(*args: Any, **kwargs: Any) -> Any:
    """Stands in for a cluster's scheduler: any graph sent to it is an error."""
    raise RuntimeError("the member's analysis was sent to the default (cluster) scheduler")


def test_member_analysis_does_not_use_the_default_scheduler(
    short_reference: Reference, tmp_path: Path
) -> None:
    store = tmp_path / "member.zarr"
    shutil.copytree(short_reference.store, store)
    with dask.config.set(scheduler=_cluster_get):
        # the stand-in works: a dask computation outside the member does reach it
        with pytest.raises(RuntimeError, match="cluster"):
            dask.delayed(sum)([1, 2]).compute()
        rec = _analyse(store, threads=2)
    assert {"events", "analysis"} <= set(list_groups(store))
    assert rec["peak_stress"] > 0.0 and rec["modulus"] > 0.0
    assert len(rec["curve_strain"]) == len(rec["curve_stress"]) > 10
