"""Shared pytest fixtures: the seeded generator, the synthetic run store and its one report, and
the session's real runs (one tiny specimen, its post-peak reference run and its short run),
defined here once so that every package's tests share them (tests/run, tests/calibrate,
tests/workflows)."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from tests.run.conftest import POST_PEAK, SHORT, SMALL_STUDY, Reference, _reference

GROUPS: dict[str, str] = {
    "specimen_store": "real_runs",
    "reference_run": "real_runs",
    "short_reference": "real_runs",
    "pipeline": "real_runs",
    "live_then_killed": "real_runs",
    "synthetic_report": "synthetic_report",
    "synthetic_store": "synthetic_report",
}
"""Fixtures whose tests run in one pytest-xdist worker (``dev.py test``: ``--dist loadgroup``),
so that each shared run or report is made once per session, not once per worker."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Put every test that uses a fixture of :data:`GROUPS` (directly or through another
    fixture) into that fixture's xdist group; without xdist the mark has no effect."""
    for item in items:
        names = getattr(item, "fixturenames", ())
        group = next((GROUPS[n] for n in names if n in GROUPS), None)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded random generator (every test's randomness comes from one)."""
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def synthetic_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The synthetic run store of ``tests/analysis/synthetic_store.py`` (known Table 3, eq 22
    and Mw answers, no DEM); read only: tests that write into a store take a copy."""
    from tests.analysis.synthetic_store import build_store

    out = tmp_path_factory.mktemp("synthetic") / "run.zarr"
    return build_store(out, rng=np.random.default_rng(20261215))


@dataclass(frozen=True)
class SyntheticReport:
    """``mcsflow report --vtk`` on a copy of the synthetic store (text mode, default folder)."""

    store: Path
    """The copy; the report wrote its ``analysis`` group into it."""
    out: Path
    """The report folder (``run.zarr.report`` next to the store)."""
    summary: dict[str, object]
    """``summary.json`` of the report."""
    stdout: str
    stderr: str


@pytest.fixture(scope="session")
def synthetic_report(
    synthetic_store: Path, tmp_path_factory: pytest.TempPathFactory
) -> SyntheticReport:
    """The session's one full report of the synthetic store (every figure rendered once)."""
    from typer.testing import CliRunner

    from mcsflow.cli import app

    store = tmp_path_factory.mktemp("synthetic_report") / "run.zarr"
    shutil.copytree(synthetic_store, store)
    r = CliRunner().invoke(app, ["report", str(store), "--vtk"])
    assert r.exit_code == 0, r.stderr
    out = store.with_name("run.zarr.report")
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    return SyntheticReport(store, out, summary, r.stdout, r.stderr)


# ------------------------------------------------ the real runs (tests/run/conftest.py helpers)
@pytest.fixture(scope="session")
def specimen_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A specimen store of the small study (generated in-process with one numba thread)."""
    import numba

    from mcsflow.commands.generate import write_specimen_store
    from mcsflow.config import load_study
    from mcsflow.specimen.build import build_specimen

    study = load_study(SMALL_STUDY)
    out = tmp_path_factory.mktemp("specimen") / "specimen.zarr"
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        spec = build_specimen(study)
    finally:
        numba.set_num_threads(old)
    write_specimen_store(spec, out, study.to_json())
    return out


@pytest.fixture(scope="session")
def reference_run(tmp_path_factory: pytest.TempPathFactory, specimen_store: Path) -> Reference:
    """The small study run past its peak to the post-peak stop through the CLI (``--json``)."""
    return _reference(tmp_path_factory.mktemp("reference"), specimen_store, "post_peak", POST_PEAK)


@pytest.fixture(scope="session")
def short_reference(tmp_path_factory: pytest.TempPathFactory, specimen_store: Path) -> Reference:
    """The small study stopped at 1 per mille (:data:`SHORT`), uninterrupted."""
    return _reference(tmp_path_factory.mktemp("short"), specimen_store, "short", SHORT)
