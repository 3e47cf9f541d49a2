"""``workflows/timestep_study.py`` tells a stable step from an unstable one.

On the tiny test specimen (``tests/run/small_study.toml``, about 720 discs, bonded state, no
damping): at f = 0.5 of the critical-step estimate the total energy never rises above its start
and no bond breaks; at f = 4 (twice the one-spring limit 2 √(m/k) of the estimate's own bodies)
the energy grows many-fold. docs/timestep.md measures the limit at 2.1-2.2 on the scale-0.1
specimen; these two factors sit far on either side of it, so the test does not hang on it.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SMALL_STUDY = ROOT / "tests" / "run" / "small_study.toml"


def _load():  # type: ignore[no-untyped-def]
    path = ROOT / "workflows" / "timestep_study.py"
    spec = importlib.util.spec_from_file_location("timestep_study", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["timestep_study"] = mod
    spec.loader.exec_module(mod)
    return mod


ts = _load()
# slow: undamped engine runs at several step sizes; run with -m slow
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def bonded(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    study = ts._load_study(SMALL_STUDY, 0.06, 1)
    out = tmp_path_factory.mktemp("ts")
    states = ts.make_states(study, None, out, 0.9, 0, lambda s: None, which=("bonded",))
    assert (out / "state_bonded.npz").is_file()
    return study, states["bonded"]


def test_stable_step_conserves_energy(bonded) -> None:  # type: ignore[no-untyped-def]
    study, state = bonded
    r = ts.trial(state, study, 0.5, steps=2000, every=250, kick=0.01, seed=1)
    assert r["status"] == "ok" and r["steps"] == 2000
    assert r["max_growth"] <= 1e-6  # undamped, platens still: E can only fall
    assert r["cracks_during"] == 0
    assert r["dt"] == pytest.approx(0.5 * r["dt_estimate"])
    assert np.all(np.isfinite(r["trace_ratio"]))


def test_unstable_step_blows_up(bonded) -> None:  # type: ignore[no-untyped-def]
    study, state = bonded
    r = ts.trial(state, study, 4.0, steps=2000, every=250, kick=0.01, seed=1)
    assert r["max_growth"] > 1.0 or r["status"] != "ok"  # at least doubled, or a run-away
