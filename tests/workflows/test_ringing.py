"""``workflows/ringing.py``: the rms of σ minus a cubic per strain window measures the ringing.

Known answer: on a smooth cubic curve plus a sine of amplitude A with many periods in each
window, the cubic cannot follow the sine, so the residual's rms is A/√2; without the sine it is
zero to rounding. The store reader stops at the peak.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import zarr

ROOT = Path(__file__).resolve().parents[2]


def _load():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("ringing", ROOT / "workflows" / "ringing.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["ringing"] = mod
    spec.loader.exec_module(mod)
    return mod


def _curve(amp: float) -> tuple[np.ndarray, np.ndarray]:
    eps = np.linspace(0.0, 3.0e-3, 3001)
    smooth = 1.4e9 * eps - 8.0e10 * eps**2 + 1.0e12 * eps**3
    return eps, smooth + amp * np.sin(2.0 * np.pi * eps / 2.0e-5)  # period 0.02 ‰


@pytest.mark.parametrize("amp", [0.0, 5.0e3])
def test_rms_of_a_sine_on_a_cubic(amp: float) -> None:
    rg = _load()
    eps, sig = _curve(amp)
    res = rg.ringing(eps, sig, [0.6, 1.0, 1.6, 2.0])
    # 1 µε sampling: 400, 600, 400 samples (± 1 where an edge falls on a sample in floating point)
    assert all(abs(w["samples"] - k) <= 1 for w, k in zip(res, (400, 600, 400), strict=True))
    for w in res:
        assert w["rms_Pa"] == pytest.approx(amp / np.sqrt(2.0), rel=0.01, abs=1e-6 * 4e6)


def test_store_read_to_the_peak_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rg = _load()
    eps, sig = _curve(2.0e3)
    post = np.linspace(3.0e-3, 3.5e-3, 200)[1:]
    eps_all = np.concatenate([eps, post])
    sig_all = np.concatenate([sig, sig[-1] * (1.0 - 400.0 * (post - 3.0e-3))])
    store = tmp_path / "run.zarr"
    h = zarr.open_group(store, mode="w", zarr_format=3).create_group("history")
    h.create_array("strain", data=eps_all)
    h.create_array("stress", data=sig_all)
    e, s = rg.read_history(store)
    assert e.size == int(np.argmax(sig_all)) + 1 and s[-1] == sig_all.max()
    png = tmp_path / "c.png"
    assert rg.main([str(store), "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["windows"][0]["rms_Pa"] == pytest.approx(2.0e3 / np.sqrt(2.0), rel=0.01)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert rg.main([str(tmp_path / "missing.zarr")]) == 2
    assert rg.main([str(store), "--windows", "1,0.5"]) == 2
