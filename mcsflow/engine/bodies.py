"""Bodies and walls of a running model: bonds installed, walls added, moved and removed, radii
changed, and what the walls feel (forces, stresses, contact counts).

:class:`Bodies` is a mixin of :class:`~mcsflow.engine.Simulation` (it works on the arrays of
:class:`~mcsflow.engine.buffers.ModelBuffers`); :func:`pairs_within` is the engine's pair search
for callers without a simulation (specimen bonding).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mcsflow.engine.buffers import ModelBuffers, grow_array
from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.forces import gather
from mcsflow.engine.kernels.neighbours import pairs_within as _pairs_within
from mcsflow.engine.kernels.step import compute_forces
from mcsflow.engine.state import BOND_INTACT, disc_mass_inertia
from mcsflow.errors import RunError
from mcsflow.materials import bond_kn, contact_class

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

THICKNESS_M = 1.0
"""Out-of-plane thickness t [m] of the wall stresses."""


def pairs_within(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    radius: npt.ArrayLike,
    gap: float = 0.0,
    rel: float = 0.0,
    clump: npt.ArrayLike | None = None,
) -> tuple[I64, I64]:
    """Disc pairs (i < j) whose surface gap d − R_i − R_j < gap + rel·(R_i + R_j) [m].

    Cell list, O(N). Discs of one clump (same id ≥ 0) are skipped. Returns int64 arrays (i, j),
    sorted by i then j.
    """
    xa = np.ascontiguousarray(x, dtype=np.float64)
    n = xa.shape[0]
    cl = (
        np.full(n, -1, dtype=np.int64)
        if clump is None
        else np.ascontiguousarray(clump, dtype=np.int64)
    )
    return _pairs_within(
        xa,
        np.ascontiguousarray(y, dtype=np.float64),
        np.ascontiguousarray(radius, dtype=np.float64),
        cl,
        1.0 + float(rel),
        float(gap),
    )


class Bodies(ModelBuffers):
    """Bonds, walls and radii of the model (mixin of :class:`~mcsflow.engine.Simulation`)."""

    def install_bonds(
        self,
        i: npt.ArrayLike,
        j: npt.ArrayLike,
        lam: npt.ArrayLike,
        pb_ten: npt.ArrayLike,
        pb_coh: npt.ArrayLike,
        *,
        phi: npt.ArrayLike = 0.0,
        beta: npt.ArrayLike = 1.0,
    ) -> I64:
        """Append parallel bonds between discs i and j; returns their bond ids (int64, (k,)).

        Class from the disc materials (0 sand-sand, 1 sand-calcite, 2 calcite-calcite); R̄ = λ̄
        min(R_i, R_j) [m]; k̄_n = Ē* / (R_i + R_j), k̄_s = k̄_n / κ̄* [Pa/m] from ``table``
        (deformability method); strengths pb_ten, pb_coh [Pa]; friction angle φ̄ [degrees]
        (default 0, PFC's); moment factor β̄ [1]. Bonds start unloaded (only later motion loads
        them). Pairs are stored with i < j.
        """
        s = self.state
        a = np.asarray(i, dtype=np.int64).ravel()
        b = np.asarray(j, dtype=np.int64).ravel()
        k = a.shape[0]
        if b.shape[0] != k:
            raise RunError("install_bonds: i and j must have the same length")
        if k and (a.min() < 0 or b.min() < 0 or max(a.max(), b.max()) >= s.n_discs):
            raise RunError("install_bonds: disc index out of range")
        if np.any(a == b):
            raise RunError("install_bonds: a bond needs two different discs")
        lo, hi = np.minimum(a, b), np.maximum(a, b)

        def col(v: npt.ArrayLike, name: str) -> F64:
            out = np.broadcast_to(np.asarray(v, dtype=np.float64), (k,)).copy()
            if not np.all(np.isfinite(out)):
                raise RunError(f"install_bonds: {name} must be finite")
            return out

        lam_a = col(lam, "lam")
        if np.any(lam_a <= 0):
            raise RunError("install_bonds: lam (radius multiplier) must be positive")
        ten, coh = col(pb_ten, "pb_ten"), col(pb_coh, "pb_coh")
        ph, be = col(phi, "phi"), col(beta, "beta")
        cls = contact_class(s.material[lo], s.material[hi]).astype(np.int64)
        ri, rj = s.radius[lo], s.radius[hi]
        emod = self.table.column("emod")[cls]
        kratio = self.table.column("kratio")[cls]
        kn = bond_kn(emod, ri, rj)
        start = s.n_bonds
        s.bond_i = np.concatenate([s.bond_i, lo])
        s.bond_j = np.concatenate([s.bond_j, hi])
        s.bond_class = np.concatenate([s.bond_class, cls])
        s.bond_rbar = np.concatenate([s.bond_rbar, lam_a * np.minimum(ri, rj)])
        s.bond_kn = np.concatenate([s.bond_kn, kn])
        s.bond_ks = np.concatenate([s.bond_ks, kn / kratio])
        s.bond_ten = np.concatenate([s.bond_ten, ten])
        s.bond_coh = np.concatenate([s.bond_coh, coh])
        s.bond_phi = np.concatenate([s.bond_phi, ph])
        s.bond_beta = np.concatenate([s.bond_beta, be])
        s.bond_lam = np.concatenate([s.bond_lam, lam_a])
        s.bond_state = np.concatenate([s.bond_state, np.full(k, BOND_INTACT, dtype=np.int64)])
        for name in ("fn", "fs", "m"):
            setattr(s, f"bond_{name}", np.concatenate([getattr(s, f"bond_{name}"), np.zeros(k)]))
        self._set_bond_history(np.concatenate([self._bond_h, np.zeros((k, 3))]))
        for name in ("fx", "fy", "ti", "tj", "brk"):
            self._bond_out[name] = grow_array(self._bond_out[name], s.n_bonds)
        self._bond_adj()
        return np.arange(start, s.n_bonds, dtype=np.int64)

    def candidate_pairs(self, gap: float = 0.0, rel: float = 0.0) -> tuple[I64, I64]:
        """Disc pairs (i < j) with surface gap < gap [m] + rel·(R_i + R_j); see pairs_within."""
        s = self.state
        return pairs_within(s.x, s.y, s.radius, gap, rel, s.clump)

    # ------------------------------------------------------------------ walls
    def add_wall(
        self, x0: float, y0: float, x1: float, y1: float, vx: float = 0.0, vy: float = 0.0
    ) -> int:
        """Add a wall segment [m] moving at (vx, vy) [m/s]; returns its id (stable)."""
        w = self.state.add_wall(x0, y0, x1, y1, vx, vy)
        for k, v in self._wall_ref.items():
            self._wall_ref[k] = np.append(v, np.inf if k in ("xref", "yref") else 0.0)
        return w

    def set_wall_velocity(self, wall: int, vx: float, vy: float) -> None:
        """Prescribe the velocity (vx, vy) [m/s] of a wall."""
        self.state.wall_vx[wall] = vx
        self.state.wall_vy[wall] = vy

    def remove_walls(self, walls: npt.ArrayLike) -> None:
        """Remove walls (they stop acting at once; ids of the others do not change)."""
        w = np.asarray(walls, dtype=np.int64).ravel()
        self.state.wall_active[w] = 0
        mask = np.isin(self._wc["w"][: int(self._iv[L.IV_NWC])], w)
        for k in ("fx", "fy", "tq"):
            self._wc[k][: mask.shape[0]][mask] = 0.0
        self._wc["fs"][:, : mask.shape[0]][:, mask] = 0.0
        self._recompute_disc_forces()

    def _recompute_disc_forces(self) -> None:
        D, _C, _W, P, WC, B, _T = self._bundles()
        with self._threads():
            gather(D, P, WC, B, self.state.n_discs, L.NCHUNK)

    def wall_positions(self) -> F64:
        """Wall end points, shape (nw, 4): x0, y0, x1, y1 [m]."""
        s = self.state
        return np.stack([s.wall_x0, s.wall_y0, s.wall_x1, s.wall_y1], axis=1)

    def wall_forces(self) -> F64:
        """Total force each wall receives from the discs, shape (nw, 2) [N per m thickness]."""
        nwc = int(self._iv[L.IV_NWC])
        w = self._wc["w"][:nwc]
        nw = self.state.n_walls
        fx = np.bincount(w, weights=-self._wc["fx"][:nwc], minlength=nw)
        fy = np.bincount(w, weights=-self._wc["fy"][:nwc], minlength=nw)
        return np.stack([fx, fy], axis=1)

    def wall_contact_counts(self) -> I64:
        """Touching disc contacts of each wall, shape (nw,) (for stiffness-based wall servos)."""
        nwc = int(self._iv[L.IV_NWC])
        touch = (self._wc["fx"][:nwc] != 0) | (self._wc["fy"][:nwc] != 0)
        w = self._wc["w"][:nwc][touch]
        return np.bincount(w, minlength=self.state.n_walls).astype(np.int64)

    def wall_stress(self, lengths: npt.ArrayLike | None = None) -> F64:
        """Normal stress on each wall [Pa], compression +: |F·n| / length (default: its length)."""
        pos = self.wall_positions()
        ex, ey = pos[:, 2] - pos[:, 0], pos[:, 3] - pos[:, 1]
        ln = np.hypot(ex, ey)
        f = self.wall_forces()
        fn = np.abs(f[:, 0] * (-ey) + f[:, 1] * ex) / np.where(ln > 0, ln, 1.0)
        use = ln if lengths is None else np.asarray(lengths, dtype=np.float64)
        return fn / np.where(use > 0, use, 1.0) / THICKNESS_M

    def mean_wall_stress(self, lengths: npt.ArrayLike | None = None) -> float:
        """Mean normal stress over the active walls [Pa] (see :meth:`wall_stress`)."""
        act = self.state.wall_active == 1
        if not np.any(act):
            return 0.0
        return float(np.mean(self.wall_stress(lengths)[act]))

    # ------------------------------------------------------------------ radii
    def scale_radii(self, factor: float | npt.ArrayLike) -> None:
        """Multiply radii by ``factor`` (scalar or (n,)), updating masses and inertias.

        For packing by radius growth. Clump members are not scaled (raise). Contact forces are
        recomputed at the new overlaps (no displacement increment).
        """
        s = self.state
        f = np.broadcast_to(np.asarray(factor, dtype=np.float64), (s.n_discs,))
        if np.any(f <= 0):
            raise RunError("scale_radii: factors must be positive")
        if np.any((s.clump >= 0) & (f != 1.0)):
            raise RunError("scale_radii: clump members cannot be scaled")
        self.set_radii(s.radius * f)

    def set_radii(self, radius: npt.ArrayLike, *, keep_mass: bool = False) -> None:
        """Set disc radii [m] (shape (n,)), updating mass and inertia from the density (unless
        ``keep_mass``: quasi-static genesis with scaled masses); neighbours are rebuilt."""
        s = self.state
        r = np.asarray(radius, dtype=np.float64)
        if r.shape != (s.n_discs,) or np.any(r <= 0):
            raise RunError("set_radii: radii must be positive, shape (n,)")
        s.radius[:] = r
        if not keep_mass:
            m, inertia = disc_mass_inertia(s.radius, s.density)
            s.mass[:] = m
            s.inertia[:] = inertia
        self._disc_f["xref"][:] = np.inf
        self._status(self._rebuild())
        with self._threads():
            compute_forces(*self._bundles_forces(), 0.0)
