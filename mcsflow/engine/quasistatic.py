"""Quasi-static controls of a running model, for specimen genesis: a friction override, scaled
masses, radius growth inside the compiled step loop, a wall stress servo, the balance measures
and the per-cell contact stress.

:class:`QuasiStatic` is a mixin of :class:`~mcsflow.engine.Simulation`; the kernels are in
:mod:`mcsflow.engine.kernels.quasistatic`. None of this is in a checkpoint except the growth and
servo arrays (a restored model has the table's friction and the masses of its state).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from mcsflow.engine.buffers import ModelBuffers
from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.quasistatic import balance, cell_stress
from mcsflow.errors import RunError

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]


class QuasiStatic(ModelBuffers):
    """Genesis controls (mixin of :class:`~mcsflow.engine.Simulation`)."""

    def set_friction(self, mu: float | None, classes: tuple[int, ...] = (0, 1, 2, 3)) -> None:
        """Contact friction μ [1] of the given classes (0 sand-sand, 1 sand-calcite,
        2 calcite-calcite, 3 wall) for the linear contacts from now on; ``None`` restores the
        table's. μ = 0 is the frictionless contact of genesis (the shear spring then carries no
        force and no torque)."""
        fric = np.ascontiguousarray(self.table.column("friction"), dtype=np.float64).copy()
        if mu is not None:
            if not mu >= 0.0:
                raise RunError(f"set_friction: mu must be >= 0, got {mu}")
            fric[list(classes)] = float(mu)
        self._classes = L.Classes(self._classes.emod, self._classes.kratio, fric)

    def set_masses(self, mass: npt.ArrayLike) -> None:
        """Set the masses [kg per m] of the discs (shape (n,); clump members are ignored, clumps
        keep theirs), with inertia m R² / 2 (density scaling for quasi-static stages: inertia
        does not matter there, a uniform mass lets the whole packing use one larger step)."""
        s = self.state
        m = np.asarray(mass, dtype=np.float64)
        if m.shape != (s.n_discs,) or not np.all(m > 0):
            raise RunError("set_masses: masses must be positive, shape (n,)")
        free = s.clump < 0
        s.mass[free] = m[free]
        s.inertia[free] = 0.5 * m[free] * s.radius[free] ** 2

    def grow_radii(self, dr: npt.ArrayLike, steps: int) -> None:
        """Grow disc i by ``dr[i]`` [m] per step over the next ``steps`` steps, inside the
        compiled step loop (masses unchanged; clump members must have dr = 0).

        The neighbour list is rebuilt when the largest displacement plus the growth since the
        last rebuild exceeds half the skin, so a skin of ~ the radius increment over a few hundred
        steps keeps rebuilds rare."""
        s = self.state
        d = np.asarray(dr, dtype=np.float64)
        if d.shape != (s.n_discs,) or not np.all(np.isfinite(d)) or np.any(d < 0):
            raise RunError("grow_radii: dr must be finite and >= 0, shape (n,)")
        if np.any((s.clump >= 0) & (d != 0.0)):
            raise RunError("grow_radii: clump members cannot grow")
        if steps < 0:
            raise RunError(f"grow_radii: steps must be >= 0, got {steps}")
        self._disc_f["dr"][:] = d
        self._iv[L.IV_GROW_LEFT] = int(steps)
        self._fp[L.FP_DRMAX] = float(d.max(initial=0.0))

    @property
    def growth_steps_left(self) -> int:
        """Steps of radius growth still to run."""
        return int(self._iv[L.IV_GROW_LEFT])

    def servo_walls(
        self,
        walls: npt.ArrayLike,
        stress: float,
        gain: float,
        v_max: float,
        *,
        lengths: npt.ArrayLike | None = None,
        normals: npt.ArrayLike | None = None,
    ) -> None:
        """Servo-control the normal stress σ = ``stress`` [Pa] on ``walls``, every step inside
        the compiled loop (:mod:`mcsflow.engine.kernels.quasistatic`): each moves along its
        normal at v = clip(G (F − σ L) / (k_n,wall N_c Δt), ±``v_max`` [m/s]), G = ``gain``.

        ``lengths`` [m]: the L of each wall (default: its segment length); ``normals`` (k, 2):
        unit normals toward the discs (default (e_y, −e_x), e the unit vector from end 0 to end 1:
        the discs lie to the right of the segment). Call again to update L (a box that strains);
        :meth:`servo_off` stops it."""
        w = np.asarray(walls, dtype=np.int64).ravel()
        s = self.state
        if w.size and (w.min() < 0 or w.max() >= s.n_walls):
            raise RunError("servo_walls: wall index out of range")
        if not (gain > 0.0 and v_max > 0.0 and stress >= 0.0):
            raise RunError("servo_walls: gain and v_max must be > 0, stress >= 0")
        ex, ey = s.wall_x1[w] - s.wall_x0[w], s.wall_y1[w] - s.wall_y0[w]
        ln = np.hypot(ex, ey)
        if normals is None:
            nrm = np.stack([ey / ln, -ex / ln], axis=1)
        else:
            nrm = np.asarray(normals, dtype=np.float64).reshape(w.size, 2)
            nrm = nrm / np.hypot(nrm[:, 0], nrm[:, 1])[:, None]
        use = ln if lengths is None else np.broadcast_to(np.asarray(lengths, float), (w.size,))
        r = self._wall_ref
        r["sv_target"][w] = stress
        r["sv_gain"][w] = gain
        r["sv_vmax"][w] = v_max
        r["sv_len"][w] = use
        r["sv_nx"][w], r["sv_ny"][w] = nrm[:, 0], nrm[:, 1]
        self._iv[L.IV_SERVO] = 1

    def servo_off(self) -> None:
        """Stop the wall servo and hold every servo wall still."""
        g = self._wall_ref["sv_gain"]
        on = g > 0
        self.state.wall_vx[on] = 0.0
        self.state.wall_vy[on] = 0.0
        g[:] = 0.0
        self._iv[L.IV_SERVO] = 0

    def balance(self) -> tuple[dict[str, float], I64]:
        """Balance measures in one compiled pass, and the contacts of each disc.

        Returns ({kinetic_energy, strain_energy [J per m] (disc-disc springs only),
        unbalanced_force (mean |ΣF + m g| over free discs and clumps), contact_force (mean normal
        force of the touching disc-disc contacts) [N per m], disc_contacts}, counts (n,): touching
        discs + touching walls per disc, bonds not counted)."""
        D, C, _W, P, WC, _B, _T = self._bundles()
        counts = np.zeros(self.state.n_discs, dtype=np.int64)
        out = np.zeros(5)
        balance(
            D, C, P, WC, self._classes, int(self._iv[L.IV_NPAIRS]), int(self._iv[L.IV_NWC]),
            int(self._iv[L.IV_PARITY]), float(self._fp[L.FP_GX]), float(self._fp[L.FP_GY]),
            counts, out,
        )  # fmt: skip
        keys = ("kinetic_energy", "strain_energy", "unbalanced_force", "contact_force")
        res: dict[str, Any] = {k: float(out[n]) for n, k in enumerate(keys)}
        res["disc_contacts"] = int(out[4])
        return res, counts

    def cell_stress(
        self, x0: float, y0: float, cw: float, ch: float, ncx: int, ncy: int
    ) -> tuple[F64, F64, F64]:
        """(Σ f·l [N m per m], Σ relative overlap [1], count) of the touching disc-disc pairs per
        cell of the grid x0 + [0, ncx) cw × y0 + [0, ncy) ch [m], by pair midpoint; shapes
        (ncy, ncx). Σ f·l / (2 A) over cells of total area A is the mean pressure of the contact
        forces there (Love-Weber average stress, isotropic part)."""
        D, _C, _W, P, _WC, _B, _T = self._bundles()
        fd, eps, cnt = np.zeros((ncy, ncx)), np.zeros((ncy, ncx)), np.zeros((ncy, ncx))
        cell_stress(D, P, int(self._iv[L.IV_NPAIRS]), x0, y0, cw, ch, fd, eps, cnt)
        return fd, eps, cnt
