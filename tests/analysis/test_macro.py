"""Table 3 parameters from analytic stress-strain curves (known answers)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcsflow.analysis import macro_parameters, table3
from mcsflow.errors import InputFileError
from tests.analysis.synthetic_store import E0, EPS_P, SIGMA_P, history_rows


def parabola(n: int = 3001) -> tuple[np.ndarray, np.ndarray]:
    """sigma = E0 eps (1 - eps / (2 eps_p)) on [0, 1.5 eps_p], eps_p on the grid."""
    eps = np.linspace(0.0, 1.5 * EPS_P, n)
    return eps, E0 * eps * (1.0 - eps / (2.0 * EPS_P))


def test_parabola_known_answers() -> None:
    eps, sig = parabola()
    m = macro_parameters(eps, sig)
    assert m.peak_stress == pytest.approx(SIGMA_P, rel=1e-12)
    assert m.peak_strain == pytest.approx(EPS_P, rel=1e-12)
    # 50 % of sigma_p at u = eps/eps_p = 1 - 1/sqrt(2): secant E0 / (4 u), tangent E0 (1 - u)
    u = 1.0 - 1.0 / math.sqrt(2.0)
    assert m.strain_50 == pytest.approx(u * EPS_P, rel=1e-5)
    assert m.modulus_secant == pytest.approx(E0 / (4.0 * u), rel=1e-5)
    # least squares over 40-60 % of sigma_p: the chord there differs from the tangent at
    # 50 % by 0.5 % on this curve, so 1 % is the stated tolerance
    assert m.modulus_tangent == pytest.approx(E0 * (1.0 - u), rel=1e-2)
    assert m.modulus_peak_secant == pytest.approx(SIGMA_P / EPS_P, rel=1e-12)


def test_linear_then_softening_all_moduli_equal_e() -> None:
    e_mod = 1.42e9
    eps = np.linspace(0.0, 5e-3, 501)
    sig = np.where(eps <= 3.4e-3, e_mod * eps, e_mod * 3.4e-3 - 2e9 * (eps - 3.4e-3))
    m = macro_parameters(eps, sig, step=np.arange(eps.size) * 10)
    assert m.modulus_secant == pytest.approx(e_mod, rel=1e-9)
    assert m.modulus_tangent == pytest.approx(e_mod, rel=1e-9)
    assert m.modulus_peak_secant == pytest.approx(e_mod, rel=1e-9)
    assert m.peak_step == 3400
    comp = m.comparison()
    assert comp["modulus"]["numerical"] == 1.42e9
    assert comp["peak_strain"]["run"] == pytest.approx(3.4e-3)


def test_table3_from_history_dataset() -> None:
    import xarray as xr

    rows = history_rows()
    ds = xr.Dataset({k: ("sample", v) for k, v in rows.items()})
    m = table3(ds)
    assert m.peak_stress == pytest.approx(SIGMA_P, rel=1e-12)
    assert m.peak_step == 6800


@pytest.mark.parametrize(
    ("eps", "sig", "needle"),
    [
        ([0.0], [1.0], "at least 2"),
        ([0.0, 1e-3], [0.0, -1.0], "never positive"),
        ([0.0, 1e-3, 2e-3], [0.0, 1.0], "differ"),
    ],
)
def test_bad_records_raise_one_line(eps: list[float], sig: list[float], needle: str) -> None:
    with pytest.raises(InputFileError, match=needle):
        macro_parameters(np.array(eps), np.array(sig))


def test_no_band_samples_gives_nan_tangent() -> None:
    m = macro_parameters(np.array([0.0, 1e-3, 2e-3]), np.array([0.0, 1e6, 0.5e6]))
    assert math.isnan(m.modulus_tangent)
    assert m.modulus_secant == pytest.approx(0.5e6 / 0.5e-3)
