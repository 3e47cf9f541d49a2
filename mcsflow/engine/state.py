"""Structure-of-arrays state of the 2-D DEM: discs, rigid clumps, walls and parallel bonds.

Units: SI, unit thickness t = 1 m (masses in kg per metre of thickness, forces in N per metre).
All float arrays are float64, all integer arrays int64 (kernel inputs, no conversion per call).
Shapes: ``(n,)`` for discs, ``(nc,)`` for clumps, ``(nw,)`` for walls, ``(nb,)`` for bonds.

The contacts (neighbour list with shear-force history) live in :class:`~mcsflow.engine.Simulation`
because they are derived from the geometry; bonds are part of the state because they are installed
once by the specimen builder and then only change state (3 bonded → 1 tension / 2 shear broken).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

THICKNESS = 1.0
"""Out-of-plane thickness t [m] used for masses, areas and inertias."""

BOND_NEVER, BOND_TENSION, BOND_SHEAR, BOND_INTACT = 0, 1, 2, 3
"""PFC bond states: 0 never bonded, 1 broken in tension, 2 broken in shear, 3 bonded."""


def _f(n: int = 0) -> F64:
    return np.zeros(n, dtype=np.float64)


def _i(n: int = 0) -> I64:
    return np.zeros(n, dtype=np.int64)


def disc_mass_inertia(radius: F64, density: F64) -> tuple[F64, F64]:
    """Disc mass m = ρ π R² t [kg] and polar inertia I = m R² / 2 [kg m²]; shapes (n,)."""
    m = density * math.pi * radius * radius * THICKNESS
    return m, 0.5 * m * radius * radius


@dataclass(eq=False)
class DemState:
    """Discs, clumps, walls and bonds as flat arrays (see module docstring for units).

    Discs: ``x, y`` [m], ``theta`` [rad], ``vx, vy`` [m/s], ``omega`` [rad/s], ``radius`` [m],
    ``density`` [kg/m³], ``mass`` [kg], ``inertia`` [kg m²], ``material`` (0 sand, 1 calcite),
    ``clump`` (clump id or -1).
    Clumps (rigid unions of member discs): centre ``clump_x, clump_y``, ``clump_theta``,
    velocities ``clump_vx, clump_vy, clump_omega``, ``clump_mass``, ``clump_inertia`` (about the
    centre), members in CSR form ``clump_ptr`` (nc+1) / ``clump_members``, and the member
    offsets ``clump_dx, clump_dy`` [m] in the body frame (at ``clump_theta = 0``).
    Walls (line segments, frictional linear contact, class ``wall``): end points
    ``wall_x0, wall_y0, wall_x1, wall_y1`` [m], prescribed velocity ``wall_vx, wall_vy`` [m/s],
    ``wall_active`` (1 active, 0 removed; indices stay stable).
    Bonds (linear parallel bond, pfc-lpbm-and-ae.md §1): discs ``bond_i < bond_j``,
    ``bond_class`` (0 sand-sand, 1 sand-calcite, 2 calcite-calcite), ``bond_rbar`` R̄ [m],
    ``bond_kn`` k̄_n and ``bond_ks`` k̄_s [Pa/m], ``bond_ten`` pb_ten and ``bond_coh`` pb_coh [Pa],
    ``bond_phi`` φ̄ [degrees], ``bond_beta`` β̄ [1], ``bond_lam`` λ̄ [1], the bond forces
    ``bond_fn`` (tension +) and ``bond_fs`` [N], moment ``bond_m`` [N m], ``bond_state`` (0-3).
    """

    x: F64 = field(default_factory=_f)
    y: F64 = field(default_factory=_f)
    theta: F64 = field(default_factory=_f)
    vx: F64 = field(default_factory=_f)
    vy: F64 = field(default_factory=_f)
    omega: F64 = field(default_factory=_f)
    radius: F64 = field(default_factory=_f)
    density: F64 = field(default_factory=_f)
    mass: F64 = field(default_factory=_f)
    inertia: F64 = field(default_factory=_f)
    material: I64 = field(default_factory=_i)
    clump: I64 = field(default_factory=_i)

    clump_x: F64 = field(default_factory=_f)
    clump_y: F64 = field(default_factory=_f)
    clump_theta: F64 = field(default_factory=_f)
    clump_vx: F64 = field(default_factory=_f)
    clump_vy: F64 = field(default_factory=_f)
    clump_omega: F64 = field(default_factory=_f)
    clump_mass: F64 = field(default_factory=_f)
    clump_inertia: F64 = field(default_factory=_f)
    clump_ptr: I64 = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    clump_members: I64 = field(default_factory=_i)
    clump_dx: F64 = field(default_factory=_f)
    clump_dy: F64 = field(default_factory=_f)

    wall_x0: F64 = field(default_factory=_f)
    wall_y0: F64 = field(default_factory=_f)
    wall_x1: F64 = field(default_factory=_f)
    wall_y1: F64 = field(default_factory=_f)
    wall_vx: F64 = field(default_factory=_f)
    wall_vy: F64 = field(default_factory=_f)
    wall_active: I64 = field(default_factory=_i)

    bond_i: I64 = field(default_factory=_i)
    bond_j: I64 = field(default_factory=_i)
    bond_class: I64 = field(default_factory=_i)
    bond_rbar: F64 = field(default_factory=_f)
    bond_kn: F64 = field(default_factory=_f)
    bond_ks: F64 = field(default_factory=_f)
    bond_ten: F64 = field(default_factory=_f)
    bond_coh: F64 = field(default_factory=_f)
    bond_phi: F64 = field(default_factory=_f)
    bond_beta: F64 = field(default_factory=_f)
    bond_lam: F64 = field(default_factory=_f)
    bond_fn: F64 = field(default_factory=_f)
    bond_fs: F64 = field(default_factory=_f)
    bond_m: F64 = field(default_factory=_f)
    bond_state: I64 = field(default_factory=_i)

    # ---------------------------------------------------------------- sizes
    @property
    def n_discs(self) -> int:
        """Number of discs."""
        return int(self.x.shape[0])

    @property
    def n_clumps(self) -> int:
        """Number of rigid clumps."""
        return int(self.clump_x.shape[0])

    @property
    def n_walls(self) -> int:
        """Number of walls (including removed ones; see ``wall_active``)."""
        return int(self.wall_x0.shape[0])

    @property
    def n_bonds(self) -> int:
        """Number of bond rows (intact and broken)."""
        return int(self.bond_i.shape[0])

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_arrays(
        cls,
        x: npt.ArrayLike,
        y: npt.ArrayLike,
        radius: npt.ArrayLike,
        density: npt.ArrayLike | float = 2650.0,
        material: npt.ArrayLike | int = 0,
        clump: npt.ArrayLike | None = None,
    ) -> DemState:
        """Discs at rest from positions [m], radii [m], density [kg/m³], material ids, clump ids.

        ``clump`` (shape (n,), -1 = free disc) groups discs into rigid clumps numbered 0..nc-1;
        the clump's mass is the sum of its members', its centre their mass centroid and its
        inertia the parallel-axis sum of the members' (overlaps counted twice, as a union of
        discs without overlap correction).
        """
        xa = np.ascontiguousarray(x, dtype=np.float64).copy()
        n = xa.shape[0]
        ya = np.ascontiguousarray(y, dtype=np.float64).copy()
        ra = np.ascontiguousarray(radius, dtype=np.float64).copy()
        rho = np.broadcast_to(np.asarray(density, dtype=np.float64), (n,)).copy()
        mat = np.broadcast_to(np.asarray(material, dtype=np.int64), (n,)).copy()
        if ya.shape != (n,) or ra.shape != (n,):
            raise ValueError("x, y and radius must have the same shape (n,)")
        if np.any(ra <= 0) or not np.all(np.isfinite(ra)):
            raise ValueError("radii must be positive and finite")
        if np.any((mat < 0) | (mat > 1)):
            raise ValueError("material ids must be 0 (sand) or 1 (calcite)")
        cl = (
            np.full(n, -1, dtype=np.int64)
            if clump is None
            else np.ascontiguousarray(clump, dtype=np.int64).copy()
        )
        m, inertia = disc_mass_inertia(ra, rho)
        st = cls(
            x=xa,
            y=ya,
            theta=_f(n),
            vx=_f(n),
            vy=_f(n),
            omega=_f(n),
            radius=ra,
            density=rho,
            mass=m,
            inertia=inertia,
            material=mat,
            clump=cl,
        )
        st.rebuild_clumps()
        return st

    def rebuild_clumps(self) -> None:
        """(Re)derive the clump arrays from ``clump`` ids, positions, masses (clumps at rest)."""
        cl = self.clump
        nc = int(cl.max()) + 1 if cl.size and cl.max() >= 0 else 0
        members = np.flatnonzero(cl >= 0)
        order = members[np.argsort(cl[members], kind="stable")]
        counts = np.bincount(cl[order], minlength=nc) if nc else np.zeros(0, dtype=np.int64)
        if nc and np.any(counts == 0):
            raise ValueError("clump ids must be 0..nc-1 without gaps")
        ptr = np.zeros(nc + 1, dtype=np.int64)
        np.cumsum(counts, out=ptr[1:])
        m = self.mass[order]
        cm = np.bincount(cl[order], weights=m, minlength=nc) if nc else _f()
        cxs = np.bincount(cl[order], weights=m * self.x[order], minlength=nc) if nc else _f()
        cys = np.bincount(cl[order], weights=m * self.y[order], minlength=nc) if nc else _f()
        cx = cxs / np.where(cm > 0, cm, 1.0)
        cy = cys / np.where(cm > 0, cm, 1.0)
        dx = self.x[order] - cx[cl[order]]
        dy = self.y[order] - cy[cl[order]]
        ci = (
            np.bincount(
                cl[order], weights=self.inertia[order] + m * (dx * dx + dy * dy), minlength=nc
            )
            if nc
            else _f()
        )
        self.clump_x, self.clump_y = cx.astype(np.float64), cy.astype(np.float64)
        self.clump_theta, self.clump_vx, self.clump_vy, self.clump_omega = (
            _f(nc),
            _f(nc),
            _f(nc),
            _f(nc),
        )
        self.clump_mass, self.clump_inertia = cm.astype(np.float64), ci.astype(np.float64)
        self.clump_ptr, self.clump_members = ptr, order.astype(np.int64)
        self.clump_dx, self.clump_dy = dx.astype(np.float64), dy.astype(np.float64)
        if members.size:
            self.vx[members] = 0.0
            self.vy[members] = 0.0
            self.omega[members] = 0.0
            self.theta[members] = 0.0

    def add_wall(
        self, x0: float, y0: float, x1: float, y1: float, vx: float = 0.0, vy: float = 0.0
    ) -> int:
        """Append a wall segment (x0, y0)-(x1, y1) [m] moving at (vx, vy) [m/s]; returns its id."""
        if x0 == x1 and y0 == y1:
            raise ValueError("a wall needs two distinct end points")
        for name, v in (("wall_x0", x0), ("wall_y0", y0), ("wall_x1", x1), ("wall_y1", y1)):
            setattr(self, name, np.append(getattr(self, name), float(v)))
        self.wall_vx = np.append(self.wall_vx, float(vx))
        self.wall_vy = np.append(self.wall_vy, float(vy))
        self.wall_active = np.append(self.wall_active, np.int64(1))
        return self.n_walls - 1

    # ---------------------------------------------------------------- dict round trip
    def to_dict(self) -> dict[str, np.ndarray]:
        """All arrays by field name (copies)."""
        return {f.name: getattr(self, f.name).copy() for f in fields(self)}

    @classmethod
    def from_dict(cls, d: dict[str, np.ndarray]) -> DemState:
        """Inverse of :meth:`to_dict` (arrays are copied and cast to the field dtypes)."""
        kw = {}
        for f in fields(cls):
            ref = getattr(cls(), f.name)
            kw[f.name] = np.ascontiguousarray(d[f.name], dtype=ref.dtype).copy()
        return cls(**kw)


def spatial_order(x: npt.ArrayLike, y: npt.ArrayLike, cell: float) -> I64:
    """Permutation that sorts discs along a Morton (Z-order) curve of cells of size ``cell`` [m].

    Apply it to the disc arrays before installing bonds so neighbours sit close in memory
    (cache-friendly for large N). Returns an int64 array of shape (n,).
    """
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    if xa.size == 0:
        return np.zeros(0, dtype=np.int64)
    ix = np.floor((xa - xa.min()) / cell).astype(np.uint64)
    iy = np.floor((ya - ya.min()) / cell).astype(np.uint64)

    def spread(v: np.ndarray) -> np.ndarray:
        v = v & np.uint64(0xFFFFFFFF)
        v = (v | (v << np.uint64(16))) & np.uint64(0x0000FFFF0000FFFF)
        v = (v | (v << np.uint64(8))) & np.uint64(0x00FF00FF00FF00FF)
        v = (v | (v << np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
        v = (v | (v << np.uint64(2))) & np.uint64(0x3333333333333333)
        v = (v | (v << np.uint64(1))) & np.uint64(0x5555555555555555)
        return v

    key = spread(ix) | (spread(iy) << np.uint64(1))
    return np.argsort(key, kind="stable").astype(np.int64)
