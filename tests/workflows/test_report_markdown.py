"""``report.md``: every figure of a report beside its numbers and the paper's.

The end-to-end check reads back the Markdown of the session's report of the synthetic run store
(``mcsflow report``, ``tests/conftest.py``; known answers, no DEM): every figure written is
shown, every image link resolves, the Table 3 rows carry the store's known numbers beside the
paper's with the right signed difference.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from mcsflow.analysis import reference
from mcsflow.plotting.report_markdown import (
    abs_diff,
    beside_paper,
    fixed,
    fmt,
    rel_diff,
    report_markdown,
)
from tests.analysis.synthetic_store import EPS_P, SIGMA_P
from tests.conftest import SyntheticReport

IMAGE = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")


def test_differences_by_hand() -> None:
    # (4.05 - 4.80) / 4.80 = -15.625 %; -7.0 - (-6.8) = -0.2 Mw units
    assert rel_diff(4.05e6, 4.80e6) == "-15.6 %"
    assert rel_diff(1.42e9, 1.42e9) == "+0.0 %"
    assert abs_diff(-7.0, -6.8) == "-0.20"
    assert fmt(4.828e6, 1e-6, 4, "MPa") == "4.828 MPa"
    assert fixed(-6.688, 2) == "-6.69"


@pytest.mark.parametrize("bad", [None, float("nan"), float("inf"), "x", True])
def test_missing_numbers_are_na(bad: object) -> None:
    assert fmt(bad) == "n/a" and fixed(bad) == "n/a"
    assert rel_diff(bad, 1.0) == "n/a" and abs_diff(1.0, bad) == "n/a"
    assert rel_diff(1.0, 0.0) == "n/a"


def _empty_summary() -> dict[str, object]:
    """A summary as a failed analysis leaves it: JSON nulls, no events, no figures."""
    t3 = {k: None for k in ("peak_stress", "peak_strain", "modulus_secant", "modulus_tangent")}
    growth = {k: None for k in ("a", "B", "d", "r2")} | {"status": "too few points", "n_points": 2}
    return {
        "store": "x.zarr",
        "table3": t3,
        "cracks": {"tensile": 0, "shear": 0},
        "crack_growth": growth,
        "points": [],
        "forces": {},
        "ae_status": "no events group (run `mcsflow analyse` first): AE statistics skipped",
        "notes": ["crack growth fit: too few points"],
        "figures": [],
    }


def test_nothing_measured_prints_na_never_a_number() -> None:
    text = report_markdown(_empty_summary())
    assert "nan" not in text.lower().replace("n/a", "") and "None" not in text
    assert "n/a" in text and "no events group" in text
    assert "![" not in text  # no figure claimed that was not written
    assert "- crack growth fit: too few points" in text


def test_nesting_moves_every_heading_down() -> None:
    top = report_markdown(_empty_summary())
    nested = report_markdown(_empty_summary(), level=2)
    h_top = [ln for ln in top.splitlines() if ln.startswith("#")]
    h_nested = [ln for ln in nested.splitlines() if ln.startswith("#")]
    assert [f"#{h}" for h in h_top] == h_nested


@pytest.fixture(scope="module")
def report_dir(synthetic_report: SyntheticReport) -> Path:
    return synthetic_report.out


def test_every_figure_is_shown_and_every_link_resolves(report_dir: Path) -> None:
    text = (report_dir / "report.md").read_text(encoding="utf-8")
    links = IMAGE.findall(text)
    pngs = {p.name for p in report_dir.glob("*.png")}
    assert len(pngs) >= 15  # stress-strain, growth, 7 force chains, histogram, G-R, maps
    assert sorted(links) == sorted(pngs)  # each PNG exactly once, no dangling link
    summary = json.loads((report_dir / "summary.json").read_text(encoding="utf-8"))
    assert set(summary["figures"]) == pngs


def test_numbers_beside_the_paper(report_dir: Path) -> None:
    text = (report_dir / "report.md").read_text(encoding="utf-8")
    lines = text.splitlines()
    sigma = next(ln for ln in lines if ln.startswith("| σ_p |"))
    # synthetic sigma_p = E0 eps_p / 2 = 4.828 MPa: +0.58 % against the paper's 4.80
    assert f"{SIGMA_P / 1e6:.4g} MPa" in sigma and "4.80 MPa" in sigma and "+0.6 %" in sigma
    eps = next(ln for ln in lines if ln.startswith("| ε_p |"))
    assert f"{EPS_P * 1e3:.4g} ‰" in eps and "+0.0 %" in eps
    mode = next(ln for ln in lines if ln.startswith("| most likely Mw bin"))
    lo, hi = reference.MW["most_likely_low"], reference.MW["most_likely_high"]
    assert f"{lo:.1f} … {hi:.1f}" in mode
    assert "| study | synthetic |" in text
    # the figure comes first, its numbers right below it
    fig5 = lines.index(next(ln for ln in lines if "(stress_strain.png)" in ln))
    assert lines.index(sigma) - fig5 < 5


def test_beside_paper_rows_follow_the_summary(report_dir: Path) -> None:
    summary = json.loads((report_dir / "summary.json").read_text(encoding="utf-8"))
    rows = {r[0]: r for r in beside_paper(summary)}
    e = rows["E, secant at 50 % σ_p (Table 3)"]
    run_e = summary["table3"]["modulus_secant"]
    expected = f"{100 * (run_e - 1.42e9) / 1.42e9:+.1f} %"
    assert e[1] == f"{run_e / 1e9:.3g} GPa" and e[3] == expected
    mw = rows["Mw range (Fig 7)"]
    assert mw[1].startswith(f"{summary['mw']['mw_min']:.2f} … {summary['mw']['mw_max']:.2f}")
