"""Loading paths of one specimen: path k > 0 moves one sand disc by a tiny offset before the run.

The near-peak failure of a large specimen is path-unstable: a run continued with one disc moved
by 10⁻¹⁵ m peaks 2–11 % away from the unperturbed run at the paper's size, and by
0.6–2.9 % at scale 0.3 (``docs/timestep.md``). A result of one run is therefore one draw of its
specimen's failure. ``study.perturbation = k`` (k ≥ 1) selects another draw of the same
specimen: before the simulation is built, one bonded sand disc (a sand disc with at least one
bond; a rattler would move nothing but itself), drawn with a Generator seeded by
(specimen seed, k), is moved by ``study.perturbation_size`` metres in a direction drawn by the
same Generator. Path 0 is the specimen as built. ``mcsflow ensemble --paths P`` runs paths
0 … P − 1 of every seed, so the spread between paths and the spread between specimens can be
told apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mcsflow.errors import ConfigError

if TYPE_CHECKING:
    from mcsflow.specimen.build import Specimen

#: tells this Generator's stream apart from the specimen builder's (same seed)
_STREAM = 0x9A7E


@dataclass(frozen=True, slots=True)
class Perturbation:
    """The move of path ``path``: disc index, offset asked for [m], and the position change
    [m] as stored (the offset rounded to the coordinates' float64 resolution)."""

    path: int
    disc: int
    size: float
    dx: float
    dy: float

    def as_attrs(self) -> dict[str, float | int]:
        """The run store's ``specimen`` group attributes that record the move."""
        return {
            "perturbation": self.path,
            "perturbation_disc": self.disc,
            "perturbation_size": self.size,
            "perturbation_dx": self.dx,
            "perturbation_dy": self.dy,
        }


def candidates(material: np.ndarray, bond_i: np.ndarray, bond_j: np.ndarray) -> np.ndarray:
    """The discs a path may move, ascending: sand discs (``material == 0``) with a bond."""
    bonded = np.zeros(np.asarray(material).shape[0], dtype=bool)
    bonded[np.asarray(bond_i, dtype=np.int64)] = True
    bonded[np.asarray(bond_j, dtype=np.int64)] = True
    return np.flatnonzero(bonded & (np.asarray(material) == 0))


def draw_perturbation(x: np.ndarray, y: np.ndarray, movable: np.ndarray, seed: int, path: int,
                      size: float) -> tuple[int, float, float]:  # fmt: skip
    """The disc of path ``path`` (one of ``movable``, :func:`candidates`) and its new (x, y) [m].

    Deterministic in (``seed``, ``path``) for the same ``movable``; ``path`` ≥ 1. Raises
    :class:`ConfigError` if ``movable`` is empty or if ``size`` is below the float64 resolution
    of the disc's coordinates (the move would change nothing).
    """
    if movable.size == 0:
        raise ConfigError("study.perturbation: the specimen has no bonded sand disc to move")
    rng = np.random.default_rng([int(seed), int(path), _STREAM])
    disc = int(movable[rng.integers(movable.size)])
    theta = float(rng.uniform(0.0, 2.0 * math.pi))
    nx = float(x[disc]) + size * math.cos(theta)
    ny = float(y[disc]) + size * math.sin(theta)
    if nx == float(x[disc]) and ny == float(y[disc]):
        raise ConfigError(
            f"study.perturbation_size: {size:g} m is below the resolution of the coordinates "
            f"of disc {disc} ({float(x[disc]):.6g}, {float(y[disc]):.6g}) m: nothing would move"
        )
    return disc, nx, ny


def perturb_specimen(spec: Specimen, seed: int, path: int, size: float) -> Perturbation | None:
    """Move the disc of path ``path`` of ``spec`` in place and record the move in
    ``spec.attrs`` (the ``specimen`` group's attributes). ``spec.x`` and ``spec.y`` are copied
    first, so arrays shared with the caller keep their values. Path 0 moves nothing: ``None``.
    A specimen that is already a path k ≥ 1 is refused (:class:`ConfigError`).
    """
    if path == 0:
        return None
    if int(spec.attrs.get("perturbation", 0)) != 0:
        raise ConfigError(
            f"study.perturbation: the specimen is already path {spec.attrs['perturbation']} of "
            "its seed; give the specimen as built (path 0)"
        )
    movable = candidates(spec.material, spec.bonds.i, spec.bonds.j)
    disc, nx, ny = draw_perturbation(spec.x, spec.y, movable, seed, path, size)
    x = np.array(spec.x, dtype=np.float64, copy=True)
    y = np.array(spec.y, dtype=np.float64, copy=True)
    dx, dy = nx - x[disc], ny - y[disc]
    x[disc], y[disc] = nx, ny
    spec.x, spec.y = x, y
    moved = Perturbation(int(path), disc, float(size), float(dx), float(dy))
    spec.attrs.update(moved.as_attrs())
    return moved
