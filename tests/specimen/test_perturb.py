"""Loading paths: path k ≥ 1 moves one sand disc by the asked offset, deterministically."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mcsflow.config.study import study_from_dict
from mcsflow.errors import ConfigError
from mcsflow.specimen.perturb import candidates, draw_perturbation, perturb_specimen

SEED = 20260101


def _spec(rng: np.random.Generator, n: int = 400) -> SimpleNamespace:
    """What the perturbation reads of a specimen: positions [m], materials, bonds, attrs.

    Sand discs 0 … n/2 − 1, calcite seeds after them (as the builder lays them); every other
    sand disc is bonded to its neighbour, disc 0 and the odd discs up to 99 are rattlers."""
    x = rng.uniform(0.0, 0.05, n)
    y = rng.uniform(0.0, 0.10, n)
    material = np.zeros(n, np.int8)
    material[n // 2 :] = 1
    i = np.arange(100, n - 1, 2)
    bonds = SimpleNamespace(i=i, j=i + 1)
    return SimpleNamespace(x=x, y=y, material=material, bonds=bonds, attrs={})


def test_one_sand_disc_moves_by_the_offset(rng: np.random.Generator) -> None:
    spec = _spec(rng)
    x0, y0 = spec.x, spec.y
    keep_x, keep_y = x0.copy(), y0.copy()
    moved = perturb_specimen(spec, SEED, 1, 1e-15)  # type: ignore[arg-type]
    assert moved is not None
    changed = np.flatnonzero((spec.x != keep_x) | (spec.y != keep_y))
    assert changed.tolist() == [moved.disc]
    assert spec.material[moved.disc] == 0 and moved.disc >= 100  # bonded sand
    # the stored change is the offset rounded to the coordinates' resolution
    assert spec.x[moved.disc] - keep_x[moved.disc] == moved.dx
    assert spec.y[moved.disc] - keep_y[moved.disc] == moved.dy
    ulp = np.spacing(keep_x[moved.disc]) + np.spacing(keep_y[moved.disc])
    assert abs(math.hypot(moved.dx, moved.dy) - 1e-15) <= 2.0 * ulp
    # the caller's arrays are not written
    assert np.array_equal(x0, keep_x) and np.array_equal(y0, keep_y)
    assert spec.attrs == moved.as_attrs()
    assert spec.attrs["perturbation"] == 1 and spec.attrs["perturbation_disc"] == moved.disc


def test_the_draw_depends_on_seed_and_path_only(rng: np.random.Generator) -> None:
    spec = _spec(rng)
    movable = candidates(spec.material, spec.bonds.i, spec.bonds.j)
    assert movable.tolist() == list(range(100, 200))  # bonded sand only, calcite 200 excluded
    args = (spec.x, spec.y, movable)
    assert draw_perturbation(*args, SEED, 3, 1e-15) == draw_perturbation(*args, SEED, 3, 1e-15)
    discs = {draw_perturbation(*args, SEED, k, 1e-15)[0] for k in range(1, 9)}
    assert len(discs) >= 6  # 8 draws among 100 discs: repeats are rare
    assert draw_perturbation(*args, SEED + 1, 1, 1e-15) != draw_perturbation(*args, SEED, 1, 1e-15)


def test_path_zero_is_the_specimen_as_built(rng: np.random.Generator) -> None:
    spec = _spec(rng)
    x, y = spec.x.copy(), spec.y.copy()
    assert perturb_specimen(spec, SEED, 0, 1e-15) is None  # type: ignore[arg-type]
    assert np.array_equal(spec.x, x) and np.array_equal(spec.y, y) and spec.attrs == {}


def test_refusals_name_the_key(rng: np.random.Generator) -> None:
    spec = _spec(rng)
    perturb_specimen(spec, SEED, 2, 1e-15)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^study.perturbation: the specimen is already path 2"):
        perturb_specimen(spec, SEED, 1, 1e-15)  # type: ignore[arg-type]
    far = _spec(rng)
    far.x += 1e3  # coordinates of 1 km: 1e-15 m is below their resolution
    far.y += 1e3
    with pytest.raises(ConfigError, match=r"^study.perturbation_size: 1e-15 m is below"):
        perturb_specimen(far, SEED, 1, 1e-15)  # type: ignore[arg-type]
    calcite = _spec(rng)
    calcite.material[:] = 1
    with pytest.raises(ConfigError, match="no bonded sand disc"):
        perturb_specimen(calcite, SEED, 1, 1e-15)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("perturbation", -1, "study.perturbation: Input should be greater than or equal to 0"),
        ("perturbation_size", 0.0, "study.perturbation_size: Input should be greater than 0"),
        ("perturbation_size", 1e-6, "study.perturbation_size: Input should be less than or equal"),
    ],
)
def test_config_keys_are_checked(key: str, value: float, message: str) -> None:
    with pytest.raises(ConfigError) as err:
        study_from_dict({"study": {key: value}}, source="s.toml")
    assert str(err.value).startswith(f"s.toml: {message}")
