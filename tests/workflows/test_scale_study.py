"""``workflows/scale_study.py`` collects ``paper_scale.py`` results into one table per scale.

Input: the committed scale-0.1 summary (``workflows/results/typical_conditions_s0.1``) and a
copy of it relabelled as scale 0.3 with σ_p doubled and other stage times (a made-up second row,
so the table must keep the rows apart and in scale order).
"""

from __future__ import annotations

import copy
import importlib.util
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
S01 = ROOT / "workflows" / "results" / "typical_conditions_s0.1"


def _load():  # type: ignore[no-untyped-def]
    path = ROOT / "workflows" / "scale_study.py"
    spec = importlib.util.spec_from_file_location("scale_study", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["scale_study"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_two_scales_in_order(tmp_path: Path) -> None:
    ss = _load()
    real = json.loads((S01 / "typical_conditions_summary.json").read_text())
    fake = copy.deepcopy(real)
    fake["pipeline"]["scale"] = 0.3
    fake["table3"]["peak_stress"] = 2 * real["table3"]["peak_stress"]
    fake["timings"] = {k: 10 * v for k, v in real["timings"].items()}
    (tmp_path / "s03").mkdir()
    (tmp_path / "s03" / "typical_conditions_summary.json").write_text(json.dumps(fake))
    assert ss.main([str(tmp_path / "s03"), str(S01), "--out", str(tmp_path / "out")]) == 0
    md = (tmp_path / "out" / "typical_conditions_scale_study.md").read_text()
    rows = [ln for ln in md.splitlines() if ln.startswith(("| 0.1 |", "| 0.3 |"))]
    assert [r[:7] for r in rows] == ["| 0.1 |", "| 0.3 |", "| 0.1 |", "| 0.3 |"]
    sigma = real["table3"]["peak_stress"] / 1e6
    assert f"| 0.1 | {sigma:.3g} |" in md and f"| 0.3 | {2 * sigma:.3g} |" in md
    total = real["timings"]["total"]
    assert f"{total:.0f} s |" in rows[0] and f"{10 * total:.0f} s |" in rows[1]
    assert "**uncalibrated**" in md
    png = (tmp_path / "out" / "typical_conditions_scale_study.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_missing_summary_is_exit_2(tmp_path: Path) -> None:
    ss = _load()
    assert ss.main([str(tmp_path), "--out", str(tmp_path / "out")]) == 2
