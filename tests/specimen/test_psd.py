"""PSD table reading, validation and sampling (Fig 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mcsflow.errors import InputFileError
from mcsflow.specimen import psd


def _write(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "psd.csv"
    p.write_text("size_mm,percent_passing\n" + body, encoding="utf-8")
    return p


def test_default_table_loads_and_matches_paper_count() -> None:
    t = psd.load_psd()
    assert t.size[0] == pytest.approx(0.075e-3)
    assert t.passing[0] == 0 and t.passing[-1] == 100
    # sand area (1 - n_2d) * 50 mm * 100 mm at n_2d = 0.1701 -> about 165,244 discs (paper)
    n = (1 - 0.1701) * 0.05 * 0.10 / t.mean_disc_area()
    assert abs(n / 165_244 - 1) < 0.01


def test_sampling_follows_table_and_mean_area() -> None:
    t = psd.load_psd()
    area = 0.8299 * 0.05 * 0.10 * 0.25
    r = psd.sample_radii(t, area, np.random.default_rng(3))
    # total area within one largest disc of the target
    assert abs(np.pi * np.sum(r**2) - area) < np.pi * (0.3e-3) ** 2 * (t.size.size - 1)
    assert psd.max_deviation(t, r) < 0.5
    # number-weighted mean area of the d^-2 sampling rule (pi d0 d1 / 4 per bin)
    assert np.pi * np.mean(r**2) == pytest.approx(t.mean_disc_area(), rel=0.02)
    assert r.min() >= t.size[0] / 2 and r.max() <= t.size[-1] / 2
    assert np.all(np.diff(r) <= 0)  # sorted, largest first


def test_generated_curve_of_known_discs() -> None:
    t = psd.PSD(size=np.array([1.0, 2.0, 3.0]), passing=np.array([0.0, 50.0, 100.0]), source="x")
    # one disc of d = 2 (area pi) and four of d = 1 (area pi/4 each): half the area has d <= 1
    r = np.array([1.0, 0.5, 0.5, 0.5, 0.5])
    curve = psd.passing_curve(t, r)
    assert curve == pytest.approx([50.0, 100.0, 100.0])


def test_same_seed_same_radii() -> None:
    t = psd.load_psd()
    a = psd.sample_radii(t, 1e-5, np.random.default_rng(7))
    b = psd.sample_radii(t, 1e-5, np.random.default_rng(7))
    assert np.array_equal(a, b)


@pytest.mark.parametrize(
    ("body", "reason"),
    [
        ("0.2,0\n0.1,100\n", "strictly increasing"),
        ("0.1,0\n0.2,120\n", "0-100"),
        ("0.1,0\n0.2,-5\n0.3,100\n", "0-100"),
        ("0.1,10\n0.2,100\n", "start at 0"),
        ("0.1,0\n0.2,60\n0.3,40\n0.4,100\n", "not decrease"),
        ("0.1,0\n0.2,abc\n", "numbers"),
        ("0.1,0\n", "two rows"),
    ],
)
def test_bad_tables_are_one_line_errors(tmp_path: Path, body: str, reason: str) -> None:
    with pytest.raises(InputFileError, match=reason) as err:
        psd.load_psd(_write(tmp_path, body))
    assert "\n" not in str(err.value)


def test_missing_file_and_bad_header(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="no such PSD file"):
        psd.load_psd(tmp_path / "nope.csv")
    p = tmp_path / "h.csv"
    p.write_text("d,p\n0.1,0\n0.2,100\n", encoding="utf-8")
    with pytest.raises(InputFileError, match="header"):
        psd.load_psd(p)


def test_incompatible_with_box() -> None:
    t = psd.load_psd()
    with pytest.raises(InputFileError, match="exceeds") as info:
        psd.check_box(t, 0.002, 0.004, 1e-6)
    # the shipped PSD's largest size is 0.6 mm: a side of 0.6 / 0.2 = 3 mm is needed
    assert "at least 3 mm" in str(info.value) and "\n" not in str(info.value)
    fine = psd.PSD(size=np.array([1e-7, 2e-7]), passing=np.array([0.0, 100.0]), source="fine")
    with pytest.raises(InputFileError, match="too fine"):
        psd.check_box(fine, 0.05, 0.1, 0.004)
