"""Irregular calcite crystals as rigid clumps of seed discs (paper section 2.2, eqs 7-13).

1. Seed discs of one radius r_s = R_min * seed_radius_factor (paper: R_min / 2) are pre-generated
   over the whole box on a hexagonal lattice of touching discs (spacing 2 r_s; row pitch √3 r_s).
   The lattice is implicit: seed (i, j) sits at x = r_s (1 + 2i + (j mod 2)), y = r_s (1 + √3 j).
2. Random polygons are drawn (eqs 7-13, one vertex count and one central angle per polygon so it
   closes; optional elliptic initial body with axis ratio q in [lo, hi], equal area to the circle of
   radius R, the vertex radius r_k being scaled by the ellipse's polar radius over R).
3. Every seed whose centre falls inside a polygon joins that crystal. Seed assignment is
   near-linear in the number of seeds: a polygon only tests the lattice seeds inside its bounding
   box (the lattice is its own spatial hash), with a crossing-number point-in-polygon test.
   A polygon that would capture a seed already taken, or no seed, is rejected (crystals never
   interpenetrate); a polygon that would overshoot the target seed count is rejected, so the
   last crystals are the small ones that fit.
4. Polygons are drawn until the seed-disc area reaches the calcite area fraction of the
   composition (eq 4) times the box area, within ``stop_tolerance`` seeds.
Seeds not inside any polygon are discarded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit

from mcsflow.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class CrystalParams:
    """Inputs of eqs 7-13 in SI units (radii in m)."""

    r_min: float
    r_max: float
    gamma: float
    n_vertices: int
    n_vertices_std: int
    axis_ratio: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        if not self.r_min < self.r_max:
            raise ConfigError(f"calcite: r_min ({self.r_min}) must be smaller than r_max")
        if not 0.0 < self.gamma < 1.0:
            raise ConfigError(f"calcite.gamma: {self.gamma} is outside (0, 1)")
        if self.n_vertices - self.n_vertices_std < 3:
            raise ConfigError("calcite: n_vertices - n_vertices_std must be at least 3")


@dataclass(frozen=True, slots=True)
class Polygons:
    """A batch of polygons (eqs 7-13); ``m`` polygons with at most ``v`` vertices.

    ``xc, yc`` centres [m] (m,); ``body_radius`` R (eq 7) [m]; ``inner, outer`` R_in, R_out
    (eq 8) [m]; ``axis_ratio`` q [1]; ``rotation`` φ [rad] (eq 13); ``count`` vertex count (m,);
    ``vx, vy`` global vertex coordinates [m] (m, v), valid for k < count (rest repeat vertex 0).
    """

    xc: FloatArray
    yc: FloatArray
    body_radius: FloatArray
    inner: FloatArray
    outer: FloatArray
    axis_ratio: FloatArray
    rotation: FloatArray
    count: IntArray
    vx: FloatArray
    vy: FloatArray

    def take(self, idx: IntArray) -> Polygons:
        """The polygons at positions ``idx``."""
        return Polygons(*(getattr(self, f)[idx] for f in self.__slots__))  # type: ignore[arg-type]

    def __len__(self) -> int:
        return int(self.xc.size)


def draw_polygons(
    n: int, p: CrystalParams, width: float, height: float, rng: np.random.Generator
) -> Polygons:
    """Draw ``n`` random polygons with centres uniform in the box [0, width] × [0, height] (m).

    Eq 7: R = R̄ + R_std (2K − 1); eq 9: ΔR = γ R (1 + K)/2; eq 8: R_in/out = R ∓ ΔR;
    eq 10: vertex count N_v uniform in [N − N_std, N + N_std], θ = 2π / N_v;
    eq 11: r_k = R_in + (R_out − R_in) K; eq 12: x_k = r_k cos(kθ), y_k = r_k sin(kθ);
    eq 13: rotation by φ = 2πK about the centre. A fresh K for every use.
    """
    r_bar = 0.5 * (p.r_max + p.r_min)
    r_std = 0.5 * (p.r_max - p.r_min)
    body = r_bar + r_std * (2.0 * rng.random(n) - 1.0)
    dr = p.gamma * body * (1.0 + rng.random(n)) / 2.0
    r_in, r_out = body - dr, body + dr
    count = rng.integers(p.n_vertices - p.n_vertices_std, p.n_vertices + p.n_vertices_std + 1, n)
    vmax = p.n_vertices + p.n_vertices_std
    k = np.arange(vmax, dtype=np.float64)[None, :]
    theta = 2.0 * np.pi / count.astype(np.float64)
    ang = k * theta[:, None]
    rk = r_in[:, None] + (r_out - r_in)[:, None] * rng.random((n, vmax))
    lo, hi = p.axis_ratio
    q = rng.uniform(lo, hi, n) if hi > lo else np.full(n, lo)
    # elliptic initial body of equal area: semi-axes a = R √q, b = R / √q; polar radius / R
    sq = np.sqrt(q)[:, None]
    polar = 1.0 / np.sqrt((np.cos(ang) / sq) ** 2 + (np.sin(ang) * sq) ** 2)
    rk = rk * polar
    lx, ly = rk * np.cos(ang), rk * np.sin(ang)
    phi = 2.0 * np.pi * rng.random(n)
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    xc, yc = width * rng.random(n), height * rng.random(n)
    vx = xc[:, None] + lx * c - ly * s
    vy = yc[:, None] + lx * s + ly * c
    pad = k >= count[:, None]
    vx = np.where(pad, vx[:, :1], vx)
    vy = np.where(pad, vy[:, :1], vy)
    return Polygons(xc, yc, body, r_in, r_out, q, phi, count.astype(np.int64), vx, vy)


@dataclass(frozen=True, slots=True)
class SeedLattice:
    """Hexagonal lattice of touching seed discs of radius ``r`` [m] filling the box."""

    r: float
    nx: int
    ny: int

    @staticmethod
    def for_box(r: float, width: float, height: float) -> SeedLattice:
        """The largest lattice of seeds of radius ``r`` [m] inside width × height [m]."""
        nx = math.floor((width - 3.0 * r) / (2.0 * r)) + 1
        ny = math.floor((height - 2.0 * r) / (math.sqrt(3.0) * r)) + 1
        if nx < 1 or ny < 1:
            raise ConfigError("calcite: seed discs do not fit in the box")
        return SeedLattice(r=r, nx=nx, ny=ny)

    @property
    def size(self) -> int:
        """Number of lattice sites."""
        return self.nx * self.ny

    def xy(self, flat: IntArray) -> tuple[FloatArray, FloatArray]:
        """Centres [m] of lattice sites by flat index j * nx + i."""
        j, i = np.divmod(np.asarray(flat, dtype=np.int64), self.nx)
        return self.r * (1.0 + 2.0 * i + (j % 2)), self.r * (1.0 + math.sqrt(3.0) * j)


@njit(cache=True)
def _inside(px: float, py: float, vx: FloatArray, vy: FloatArray, n: int) -> bool:
    """Crossing-number point-in-polygon test for a polygon of ``n`` vertices."""
    inside = False
    j = n - 1
    for i in range(n):
        xi, yi, xj, yj = vx[i], vy[i], vx[j], vy[j]
        if (yi > py) != (yj > py):
            xcross = xi + (py - yi) * (xj - xi) / (yj - yi)
            if px < xcross:
                inside = not inside
        j = i
    return inside


@njit(cache=True)
def assign_seeds_kernel(
    vx: FloatArray,
    vy: FloatArray,
    count: IntArray,
    r: float,
    nx: int,
    ny: int,
    owner: npt.NDArray[np.int32],
    placed: int,
    target: int,
    tol: int,
    first_id: int,
    accepted: npt.NDArray[np.bool_],
    buf: IntArray,
) -> tuple[int, int, int]:
    """Assign lattice seeds to polygons in order, writing crystal ids into ``owner`` (ny*nx,).

    Returns (seeds placed so far, crystals accepted so far + first_id, polygons examined).
    A polygon is accepted when it captures >= 1 free seed, no taken seed, and does not push the
    count past ``target``. Stops once ``placed >= target - tol``. Cost: the lattice sites in each
    polygon's bounding box (no seeds x polygons loop).
    """
    h = math.sqrt(3.0) * r
    next_id = first_id
    m = vx.shape[0]
    examined = 0
    for p in range(m):
        if placed >= target - tol:
            break
        examined += 1
        n = count[p]
        x0, x1 = vx[p, 0], vx[p, 0]
        y0, y1 = vy[p, 0], vy[p, 0]
        for k in range(1, n):
            x0 = min(x0, vx[p, k])
            x1 = max(x1, vx[p, k])
            y0 = min(y0, vy[p, k])
            y1 = max(y1, vy[p, k])
        j0 = max(0, int(np.ceil((y0 - r) / h)))
        j1 = min(ny - 1, int(np.floor((y1 - r) / h)))
        got = 0
        clash = False
        for j in range(j0, j1 + 1):
            y = r + h * j
            off = r * (1.0 + (j % 2))
            i0 = max(0, int(np.ceil((x0 - off) / (2.0 * r))))
            i1 = min(nx - 1, int(np.floor((x1 - off) / (2.0 * r))))
            for i in range(i0, i1 + 1):
                x = off + 2.0 * r * i
                if _inside(x, y, vx[p], vy[p], n):
                    s = j * nx + i
                    if owner[s] >= 0:
                        clash = True
                        break
                    if got >= buf.size:
                        clash = True
                        break
                    buf[got] = s
                    got += 1
            if clash:
                break
        if clash or got == 0 or placed + got > target:
            continue
        for q in range(got):
            owner[buf[q]] = next_id
        accepted[p] = True
        next_id += 1
        placed += got
    return placed, next_id, examined


@dataclass(frozen=True, slots=True)
class CrystalSet:
    """Crystals and their seeds.

    ``polygons`` the accepted polygons (n_c); ``seed_x, seed_y`` seed centres [m] (n_s,), grouped
    by crystal; ``seed_crystal`` crystal id of each seed (n_s,); ``seed_radius`` r_s [m];
    ``target_seeds`` seed count the area fraction asked for; ``polygons_drawn`` polygons tried.
    """

    polygons: Polygons
    seed_x: FloatArray
    seed_y: FloatArray
    seed_crystal: IntArray
    seed_radius: float
    target_seeds: int
    polygons_drawn: int
    lattice: SeedLattice

    @property
    def n_crystals(self) -> int:
        """Number of crystals."""
        return len(self.polygons)

    def seed_counts(self) -> IntArray:
        """Seeds per crystal, shape (n_c,)."""
        return np.bincount(self.seed_crystal, minlength=self.n_crystals).astype(np.int64)


def generate_crystals(
    p: CrystalParams,
    seed_radius: float,
    calcite_fraction: float,
    width: float,
    height: float,
    rng: np.random.Generator,
    *,
    stop_tolerance: float = 0.002,
    batch: int = 512,
    max_draws_factor: float = 100.0,
) -> CrystalSet:
    """Crystals whose seed-disc area is ``calcite_fraction`` × width × height (eq 4).

    ``stop_tolerance`` relative tolerance on the seed count (at least 3 seeds). Raises
    :class:`ConfigError` if the fraction cannot be reached (lattice too small, or too many
    rejected polygons).
    """
    lat = SeedLattice.for_box(seed_radius, width, height)
    seed_area = math.pi * seed_radius**2
    target = round(calcite_fraction * width * height / seed_area)
    if target <= 0:
        raise ConfigError("composition: calcite fraction gives no calcite seed in this box")
    # hex lattice density π/(2√3) = 0.9069: polygons must cover target / 0.9069 of the box
    if target > 0.5 * lat.size:
        raise ConfigError(
            f"composition: calcite fraction {calcite_fraction:.3g} cannot be packed as "
            "non-overlapping crystals (needs more than half of the seed lattice)"
        )
    tol = max(3, round(stop_tolerance * target))
    owner = np.full(lat.size, -1, dtype=np.int32)
    # a polygon fits in a circle of radius R_out <= R_max (1 + γ) √2 (ellipse): bound its seeds
    r_cap = p.r_max * (1.0 + p.gamma) * math.sqrt(2.0) + 2.0 * seed_radius
    buf = np.empty(int(math.pi * r_cap**2 / (2.0 * math.sqrt(3.0) * seed_radius**2)) + 64, np.int64)
    kept: list[Polygons] = []
    placed, next_id, drawn = 0, 0, 0
    mean_area = math.pi * ((p.r_max + p.r_min) / 2.0) ** 2
    max_draws = int(max_draws_factor * (target * seed_area / (0.9 * mean_area) + 10))
    while placed < target - tol:
        if drawn > max_draws:
            raise ConfigError(
                f"composition: could not pack calcite fraction {calcite_fraction:.3g} as "
                f"crystals ({placed} of {target} seeds after {drawn} polygons)"
            )
        polys = draw_polygons(batch, p, width, height, rng)
        accepted = np.zeros(batch, dtype=np.bool_)
        placed, next_id, examined = assign_seeds_kernel(
            polys.vx, polys.vy, polys.count, seed_radius, lat.nx, lat.ny,
            owner, placed, target, tol, next_id, accepted, buf,
        )  # fmt: skip
        drawn += examined
        kept.append(polys.take(np.flatnonzero(accepted)))
    polys_all = Polygons(
        *(np.concatenate([getattr(b, f) for b in kept]) for f in Polygons.__slots__)  # type: ignore[arg-type]
    )
    flat = np.flatnonzero(owner >= 0)
    crystal = owner[flat].astype(np.int64)
    order = np.argsort(crystal, kind="stable")
    flat, crystal = flat[order], crystal[order]
    sx, sy = lat.xy(flat)
    return CrystalSet(
        polygons=polys_all,
        seed_x=sx,
        seed_y=sy,
        seed_crystal=crystal,
        seed_radius=seed_radius,
        target_seeds=target,
        polygons_drawn=drawn,
        lattice=lat,
    )
