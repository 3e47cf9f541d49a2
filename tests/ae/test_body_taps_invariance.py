"""Body taps (store layout 3): the catalog of an engine run does not depend on the numbering or
the frame, and equals eq 17 summed contact by contact.

A bonded lattice squeezed between two platens (tests/engine/helpers.bonded_specimen, 30 % of
the discs calcite) breaks bonds quickly; its store (cracks, break-step taps, body taps) is
analysed as written, then

* renumbered (a random permutation of the discs and crystals, each crack's two discs swapped
  with probability 1/2, the cracks of a step and the rows of each crack and of each step
  shuffled): every catalog variable identical, floats to 1e-12 relative;
* rotated by 0.7 rad and translated by (0.05, -0.03) m: scalars unchanged, the tensor rotated
  (M' = Q M Q^T), the centre moved with the model.

The catalog of a one-crack engine event against eq 17 built from ``Simulation.contacts()``
step by step: tests/ae/test_engine_known_answer.py; the body rows against contacts():
tests/engine/test_taps.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mcsflow.ae.run import analyse_run
from mcsflow.ae.synthetic import move_store, renumber_store
from mcsflow.config.ae import AEConfig
from mcsflow.io import RunStore
from mcsflow.materials import load_table
from tests.engine.helpers import bonded_specimen

W = 40
CFG = AEConfig(window="steps", window_steps=12, cluster="contact")
SCALARS = ("m0", "mw", "m1", "m2", "source_type", "energy", "me", "antisym_ratio")
TENSOR = ("mxx", "mxy", "myx", "myy")


@pytest.fixture(scope="module")
def run_store(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    sim = bonded_specimen(load_table(), window_max=W, threads=1)
    sim.run(900)
    path = tmp_path_factory.mktemp("bt") / "run.zarr"
    store = RunStore.create(path, config_json=json.dumps({"ae": {}}), seed=0)
    store.set_group_attrs("ae_taps", window_max=W, timestep=sim.dt)
    store.cracks.append(sim.drain_cracks(final=True))
    store.ae_taps.append(sim.drain_taps(final=True))
    store.ae_body_taps.append(sim.drain_body_taps(final=True))
    store.close(complete=True)
    return path, sim.state.n_discs


@pytest.fixture(scope="module")
def reference(run_store: tuple[Path, int]) -> xr.Dataset:
    ev = analyse_run(run_store[0], CFG, workers=0, write=False)
    assert ev.sizes["event"] >= 10
    assert int(ev.n_cracks.max()) >= 3  # clustered events
    # M0 = 0 only where a pair's one bond was its only contact (an internal force)
    assert np.mean(ev.m0.values > 0.0) > 0.8
    assert ev.attrs["layout_note"].startswith("store layout 3")
    return ev


def _by_time(ev: xr.Dataset) -> xr.Dataset:
    """Events in (start step, first crack) order: events opened in one step are numbered by
    their crack points' x, which a rotation reorders."""
    return ev.isel(event=np.lexsort((ev.first_crack.values, ev.start_step.values)))


def _close(a: xr.Dataset, b: xr.Dataset, names: tuple[str, ...]) -> None:
    """Scalars equal to 1e-12 relative, on the events whose M0 is above rounding noise (a pair
    whose only contact was its bond has M0 = 0 up to the rounding of its terms: 1e-15 N m
    against 1e-1 .. 1e1); M0 itself to 1e-12 of the catalog's largest."""
    m0 = a["m0"].values
    real = m0 > 1e-9 * m0.max()
    assert np.all(np.abs(b["m0"].values - m0) <= 1e-12 * m0.max())
    eig = np.maximum(np.abs(a["m1"].values), np.abs(a["m2"].values))[real]
    for k in names:
        x, y = a[k].values[real], b[k].values[real]
        # eigenvalues to 1e-12 of the larger one; the source type (percent) and the
        # antisymmetric share (a ratio) absolutely; the rest relative
        tol = {"m1": 1e-12 * eig, "m2": 1e-12 * eig, "source_type": 1e-10}.get(k)
        if k == "antisym_ratio":
            tol = 1e-12
        if tol is None:
            tol = 1e-12 * np.abs(x)
        assert np.all(np.abs(y - x) <= tol), k


@pytest.mark.parametrize("seed", [1, 2])
def test_renumbering(
    run_store: tuple[Path, int], reference: xr.Dataset, tmp_path: Path, seed: int
) -> None:
    src, n_disc = run_store
    dst = tmp_path / "renumbered.zarr"
    order = renumber_store(src, dst, seed, n_disc, 0)
    ev = analyse_run(dst, CFG, workers=0, write=False)
    assert ev.sizes["event"] == reference.sizes["event"]
    _close(reference, ev, (*SCALARS, "x", "y"))
    m = np.abs(reference[list(TENSOR)].to_array().values).max()
    for k in TENSOR:
        assert np.all(np.abs(ev[k].values - reference[k].values) <= 1e-12 * m), k
    for k in ("start_step", "end_step", "peak_step", "n_cracks", "n_bodies", "n_contacts",
              "truncated", "n_tensile", "n_shear"):  # fmt: skip
        assert np.array_equal(ev[k].values, reference[k].values), k
    assert np.array_equal(order[ev.first_crack.values], reference.first_crack.values)


def test_rigid_motion(run_store: tuple[Path, int], reference: xr.Dataset, tmp_path: Path) -> None:
    src, _ = run_store
    dst = tmp_path / "moved.zarr"
    angle, shift = 0.7, np.array([0.05, -0.03])
    move_store(src, dst, angle, (0.05, -0.03))
    ev = _by_time(analyse_run(dst, CFG, workers=0, write=False))
    assert ev.sizes["event"] == reference.sizes["event"]
    reference = _by_time(reference)
    assert np.array_equal(ev.first_crack.values, reference.first_crack.values)
    _close(reference, ev, SCALARS)
    q = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    m = reference[list(TENSOR)].to_array().values.T.reshape(-1, 2, 2)
    got = ev[list(TENSOR)].to_array().values.T.reshape(-1, 2, 2)
    want = q @ m @ q.T
    assert np.all(np.abs(got - want) <= 1e-12 * np.abs(m).max())
    c = (q @ np.stack([reference.x.values, reference.y.values])) + shift[:, None]
    np.testing.assert_allclose(np.stack([ev.x.values, ev.y.values]), c, rtol=1e-12)
    assert np.array_equal(ev.peak_step.values, reference.peak_step.values)
