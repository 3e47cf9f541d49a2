"""Notebooks are code: every ``workflows/*.ipynb`` runs top to bottom on a small run store.

Executed with nbclient on an ipykernel (the ``dev`` extra) against the synthetic run store of
``tests/analysis/synthetic_store.py`` (known Table 3, eq 22 and Mw answers, no DEM), passed to
the notebook through the environment variable ``MCSFLOW_RUN``. A notebook whose code no longer
matches the package fails here with the cell's traceback.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from mcsflow.analysis import analyse_store
from tests.analysis.synthetic_store import SIGMA_P

nbformat = pytest.importorskip("nbformat", reason="needs the dev extra (nbformat)")
nbclient = pytest.importorskip("nbclient", reason="needs the dev extra (nbclient, ipykernel)")

WORKFLOWS = Path(__file__).resolve().parents[2] / "workflows"
NOTEBOOKS = sorted(WORKFLOWS.glob("*.ipynb"))
#: Per-cell limit [s]: the slowest cell renders five figures; a loaded 2-core machine needs
#: tens of seconds for the first matplotlib import, so the limit is generous.
CELL_TIMEOUT = 300


def test_there_are_notebooks() -> None:
    assert WORKFLOWS / "read_run.ipynb" in NOTEBOOKS


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_committed_without_outputs(path: Path) -> None:
    """Notebooks are committed clean (no outputs, no counts): diffs show code only."""
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, path.name


def _execute(path: Path, store: Path, cwd: Path) -> nbformat.NotebookNode:
    nb = nbformat.read(path, as_version=4)
    env = {"MCSFLOW_RUN": str(store), "MPLBACKEND": "Agg", "JUPYTER_PLATFORM_DIRS": "1"}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the kernel inherits this process's environment
    try:
        client = nbclient.NotebookClient(
            nb, timeout=CELL_TIMEOUT, kernel_name="python3", resources={"metadata": {"path": cwd}}
        )
        client.execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return nb


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # jupyter_client/zmq internals
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path: Path, synthetic_store: Path, tmp_path: Path) -> None:
    nb = _execute(path, synthetic_store, tmp_path)
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    errors = [o for o in outputs if o.output_type == "error"]
    assert not errors, errors
    if path.name != "read_run.ipynb":
        return
    # read_run.ipynb: the figures and the numbers of the synthetic store
    pngs = [o for o in outputs if "data" in o and "image/png" in o["data"]]
    # stress-strain, crack growth, Mw histogram, Gutenberg-Richter, one force-chain map per
    # snapshot (A-E, peak, final), one cloud map per point that has events
    res = analyse_store(synthetic_store)
    n_maps = int((res.maps["map_events"].values > 0).sum())
    assert len(res.segments) == 7 and n_maps >= 5
    assert len(pngs) == 4 + len(res.segments) + n_maps
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    comparison, _ = json.JSONDecoder().raw_decode(nb.cells[2].outputs[0]["text"])
    assert comparison["peak_stress"]["run"] == pytest.approx(SIGMA_P, rel=1e-12)
    assert comparison["peak_stress"]["numerical"] == 4.80e6
    assert '"mode_low": -6.8' in text  # synthetic Mw ~ N(-6.7, 0.25): the paper's bin
