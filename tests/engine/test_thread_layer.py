"""The threading layer: OpenMP with passive waiting, workqueue as the fallback, the user's choice
kept, and the same bytes whichever layer runs the kernels."""

from __future__ import annotations

import ctypes.util
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from mcsflow.engine import thread_layer

ROOT = Path(__file__).resolve().parents[2]
OWN_KEYS = (
    thread_layer.LAYER_ENV,
    thread_layer.PRIORITY_ENV,
    thread_layer.WAIT_ENV,
    "NUMBA_NUM_THREADS",
)

# a fresh interpreter: which layer ran, the wait policy it saw, a digest of a break-heavy run
PROBE = """
import hashlib, json, os, sys
pre = sys.argv[1]
if pre == "gomp":
    import ctypes
    ctypes.CDLL(sys.argv[2])
import numba
import mcsflow.engine
from mcsflow.materials import load_table
from tests.engine.helpers import bonded_specimen
sim = bonded_specimen(load_table(), threads=2)
sim.run(600)
h = hashlib.sha256()
s = sim.state
for k in ("x", "y", "theta", "vx", "vy", "omega", "bond_fn", "bond_fs", "bond_m", "bond_state"):
    h.update(getattr(s, k).tobytes())
for k, v in sorted(sim.drain_cracks(final=True).items()):
    h.update(k.encode()); h.update(v.tobytes())
print(json.dumps({"layer": numba.threading_layer(), "wait": os.environ.get("OMP_WAIT_POLICY"),
                  "cracks": int(sum(sim.crack_counts())), "digest": h.hexdigest()}))
"""


def _omp_loads() -> bool:
    env = {k: v for k, v in os.environ.items() if k not in OWN_KEYS}
    res = subprocess.run(
        [sys.executable, "-c", "import numba.np.ufunc.omppool"], env=env, capture_output=True
    )
    return res.returncode == 0


def _probe(extra_env: dict[str, str], pre: str = "none", lib: str = "") -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if k not in OWN_KEYS}
    env |= {"PYTHONPATH": str(ROOT), "NUMBA_NUM_THREADS": "2", **extra_env}
    res = subprocess.run(
        [sys.executable, "-c", PROBE, pre, lib],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------ the decision itself
def test_clean_environment_asks_for_openmp_with_passive_waiting() -> None:
    env: dict[str, str] = {}
    assert thread_layer.choose(env, gomp_already_loaded=False) == "default"
    assert env == {"OMP_WAIT_POLICY": "passive"}
    assert thread_layer.PRIORITY[:2] == ["omp", "workqueue"]


def test_a_wait_policy_already_set_is_kept() -> None:
    env = {"OMP_WAIT_POLICY": "active"}
    assert thread_layer.choose(env, gomp_already_loaded=True) == "default"
    assert env == {"OMP_WAIT_POLICY": "active"}


@pytest.mark.parametrize("key", [thread_layer.LAYER_ENV, thread_layer.PRIORITY_ENV])
def test_the_users_layer_wins_and_nothing_is_changed(key: str) -> None:
    env = {key: "workqueue" if key == thread_layer.LAYER_ENV else "workqueue,omp,tbb"}
    before = dict(env)
    assert thread_layer.choose(env, gomp_already_loaded=False) == "user"
    assert env == before


def test_libgomp_loaded_without_a_policy_falls_back_to_workqueue() -> None:
    env: dict[str, str] = {}
    assert thread_layer.choose(env, gomp_already_loaded=True) == "workqueue"
    assert env == {}  # too late to set: libgomp read its environment when it was loaded


def test_gomp_loaded_reads_the_memory_map(tmp_path: Path) -> None:
    with_gomp = tmp_path / "maps_a"
    with_gomp.write_text("7f00-7f10 r-xp 0 08:01 1 /usr/lib/x86_64-linux-gnu/libgomp.so.1.0.0\n")
    without = tmp_path / "maps_b"
    without.write_text("7f00-7f10 r-xp 0 08:01 1 /usr/lib/x86_64-linux-gnu/libm.so.6\n")
    assert thread_layer.gomp_loaded(with_gomp)
    assert not thread_layer.gomp_loaded(without)
    assert not thread_layer.gomp_loaded(tmp_path / "missing")


# ------------------------------------------------------------------ in a fresh interpreter
def test_fresh_process_layers_and_identical_results() -> None:
    """Default: OpenMP (passive) where it loads, else workqueue; the user's workqueue is
    honoured without touching the wait policy; both give the same bytes (breaks included)."""
    default = _probe({})
    forced = _probe({thread_layer.LAYER_ENV: "workqueue"})
    assert default["layer"] == ("omp" if _omp_loads() else "workqueue")
    assert default["wait"] == "passive"
    assert forced["layer"] == "workqueue"
    assert forced["wait"] is None
    assert default["cracks"] > 10  # a break-heavy run
    assert default["digest"] == forced["digest"]


def test_fresh_process_with_libgomp_already_loaded_takes_workqueue() -> None:
    lib = ctypes.util.find_library("gomp")
    if lib is None:
        pytest.skip("no libgomp on this machine")
    res = _probe({}, pre="gomp", lib=lib)
    assert res["layer"] == "workqueue"
    assert res["wait"] is None
