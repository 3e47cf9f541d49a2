"""Diagnostics of a running model: contact counts, energies, unbalanced force, critical time
step, the contacts table and crack counts.

:class:`Diagnostics` is a mixin of :class:`~mcsflow.engine.Simulation`; everything here reads the
arrays of :class:`~mcsflow.engine.buffers.ModelBuffers` and changes nothing.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from mcsflow.engine.buffers import ModelBuffers
from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels import measures
from mcsflow.engine.state import BOND_INTACT

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]


class Diagnostics(ModelBuffers):
    """Read-only measures of the model (mixin of :class:`~mcsflow.engine.Simulation`)."""

    def _touching_pairs(self) -> tuple[I64, I64, np.ndarray, F64]:
        npairs = int(self._iv[L.IV_NPAIRS])
        s = self.state
        i = self._pairs["pi"][:npairs]
        j = self._pairs["pj"][:npairs]
        d = np.hypot(s.x[j] - s.x[i], s.y[j] - s.y[i])
        ov = s.radius[i] + s.radius[j] - d
        touch = ov > 0
        return i, j, touch, ov

    def contact_counts(self, *, walls: bool = True) -> I64:
        """Contacts per disc (n,): touching discs or intact bonds (counted once), + walls."""
        s = self.state
        out = np.empty(s.n_discs, dtype=np.int64)
        nwc = int(self._iv[L.IV_NWC])
        measures.contact_counts(
            s.x, s.y, s.radius, self._pairs["pi"], self._pairs["pj"], int(self._iv[L.IV_NPAIRS]),
            s.bond_i, s.bond_j, s.bond_state, self._badj_ptr, self._badj, self._wc["d"],
            self._wc["fx"], self._wc["fy"], nwc, walls, out,
        )  # fmt: skip
        return out

    def in_contact(self, *, walls: bool = True) -> npt.NDArray[np.bool_]:
        """Mask (n,) of the discs with at least one contact: ``contact_counts(walls=walls) > 0``,
        found per disc in one parallel pass that stops at the first contact (a history sample
        asks for it to find the specimen body)."""
        s = self.state
        out = np.empty(s.n_discs, dtype=np.uint8)
        p, w = self._pairs, self._wc
        with self._threads():
            measures.in_contact(
                s.x, s.y, s.radius, p["pi"], p["pj"], p["ptr"], p["in_ptr"], p["in_idx"],
                s.bond_state, self._badj_ptr, self._badj, w["ptr"], w["fx"], w["fy"], walls,
                L.NCHUNK, out,
            )  # fmt: skip
        return out.view(np.bool_)

    def kinetic_energy(self, *, synchronous: bool = False) -> float:
        """Translational + rotational kinetic energy [J per m].

        Default: from the stored half-step velocities v(t − Δt/2) (as PFC reports it).
        ``synchronous=True``: from v(t) = v(t − Δt/2) + F(t) Δt / (2m), undamped (the
        velocity-Verlet energy, for conservation checks).
        """
        s = self.state
        free = s.clump < 0
        vx, vy, om = s.vx[free], s.vy[free], s.omega[free]
        cvx, cvy, com = s.clump_vx, s.clump_vy, s.clump_omega
        if synchronous:
            h = 0.5 * self.dt
            f = self._disc_f
            gx, gy = self._fp[L.FP_GX], self._fp[L.FP_GY]
            vx = vx + h * (f["fx"][free] / s.mass[free] + gx)
            vy = vy + h * (f["fy"][free] / s.mass[free] + gy)
            om = om + h * f["tq"][free] / s.inertia[free]
            if s.n_clumps:
                c = s.clump
                mem = c >= 0
                nc = s.n_clumps
                fx = np.bincount(c[mem], weights=f["fx"][mem], minlength=nc)
                fy = np.bincount(c[mem], weights=f["fy"][mem], minlength=nc)
                rx = s.x[mem] - s.clump_x[c[mem]]
                ry = s.y[mem] - s.clump_y[c[mem]]
                tq = np.bincount(
                    c[mem],
                    weights=f["tq"][mem] + rx * f["fy"][mem] - ry * f["fx"][mem],
                    minlength=nc,
                )
                cvx = cvx + h * (fx / s.clump_mass + gx)
                cvy = cvy + h * (fy / s.clump_mass + gy)
                com = com + h * tq / s.clump_inertia
        e = 0.5 * np.sum(s.mass[free] * (vx**2 + vy**2)) + 0.5 * np.sum(s.inertia[free] * om**2)
        e += 0.5 * np.sum(s.clump_mass * (cvx**2 + cvy**2))
        e += 0.5 * np.sum(s.clump_inertia * com**2)
        return float(e)

    def strain_energy(self) -> float:
        """Elastic energy in linear springs, wall springs and bonds [J per m]
        (:func:`mcsflow.engine.kernels.measures.strain_energy`: the terms in parallel, their sum
        in row order)."""
        s = self.state
        p = int(self._iv[L.IV_PARITY])
        npairs, nwc = int(self._iv[L.IV_NPAIRS]), int(self._iv[L.IV_NWC])
        terms = np.empty(npairs + nwc + s.n_bonds)
        with self._threads():
            e = measures.strain_energy(
                s.x, s.y, s.radius, s.material, self._pairs["pi"], self._pairs["pj"],
                self._pairs["fs"][p], npairs, self.table.column("emod"),
                self.table.column("kratio"), self._wc["fx"], self._wc["fy"], self._wc["fs"][p],
                nwc, s.bond_state, s.bond_rbar, s.bond_kn, s.bond_ks, self._bond_h, 1.0,
                L.NCHUNK, terms,
            )  # fmt: skip
        return float(e)

    def unbalanced_force_ratio(self) -> float:
        """Mean unbalanced force over free bodies / mean contact force magnitude [1]."""
        s = self.state
        f = self._disc_f
        free = s.clump < 0
        unb = np.hypot(f["fx"][free] + s.mass[free] * self._fp[L.FP_GX],
                       f["fy"][free] + s.mass[free] * self._fp[L.FP_GY])  # fmt: skip
        c = self.contacts()
        mag = np.hypot(c["fx"], c["fy"])
        mag = mag[mag > 0]
        if mag.size == 0:
            return 0.0 if unb.size == 0 or np.all(unb == 0) else math.inf
        return float(np.mean(unb) / np.mean(mag))

    def critical_timestep(self) -> float:
        """Critical step estimate: min over bodies of √(m / k_tran) and √(I / k_rot) [s].

        A run steps with ``engine.safety_factor`` × this estimate and refuses more than
        :data:`mcsflow.config.engine.STABLE_FACTOR` (√2) times it.

        k_tran sums max(k_n, k_s) of touching linear contacts (incl. walls) and max(k̄_n, k̄_s)·Ā
        of intact bonds; k_rot sums k_s a² (a = lever arm to the contact point) and
        k̄_s Ā a² + k̄_n Ī of bonds. Every disc counts at least one linear contact with an equal
        disc of its own material (so loose discs get a finite step). Clumps use their rigid-body
        mass and inertia with the members' stiffnesses (rotational: + k_tran·|offset|²).
        """
        s = self.state
        n = s.n_discs
        if n == 0:
            return math.inf
        kt = np.zeros(n)
        kr = np.zeros(n)
        emod, kra = self.table.column("emod"), self.table.column("kratio")
        i, j, touch, ov = self._touching_pairs()
        i, j, ov = i[touch], j[touch], ov[touch]
        cls = s.material[i] + s.material[j]
        ri, rj = s.radius[i], s.radius[j]
        kn = 2.0 * np.minimum(ri, rj) * emod[cls] / (ri + rj)
        ks = kn / kra[cls]
        ktr = np.maximum(kn, ks)
        for d, a in ((i, ri - 0.5 * ov), (j, rj - 0.5 * ov)):
            kt += np.bincount(d, weights=ktr, minlength=n)
            kr += np.bincount(d, weights=ks * a * a, minlength=n)
        nwc = int(self._iv[L.IV_NWC])
        if nwc:
            wt = (self._wc["fx"][:nwc] != 0) | (self._wc["fy"][:nwc] != 0)
            dw = self._wc["d"][:nwc][wt]
            knw = 2.0 * emod[3]
            ksw = knw / kra[3]
            kt += np.bincount(dw, minlength=n) * max(knw, ksw)
            kr += np.bincount(dw, weights=ksw * s.radius[dw] ** 2, minlength=n)
        ib = s.bond_state == BOND_INTACT
        if np.any(ib):
            bi, bj = s.bond_i[ib], s.bond_j[ib]
            rb = s.bond_rbar[ib]
            area, inert = 2.0 * rb, (2.0 / 3.0) * rb**3
            knb, ksb = s.bond_kn[ib], s.bond_ks[ib]
            dist = np.hypot(s.x[bj] - s.x[bi], s.y[bj] - s.y[bi])
            g = dist - s.radius[bi] - s.radius[bj]
            for d, a in ((bi, s.radius[bi] + 0.5 * g), (bj, s.radius[bj] + 0.5 * g)):
                kt += np.bincount(d, weights=np.maximum(knb, ksb) * area, minlength=n)
                kr += np.bincount(d, weights=ksb * area * a * a + knb * inert, minlength=n)
        own = 2.0 * s.radius * emod[2 * s.material] / (2.0 * s.radius)
        own_s = own / kra[2 * s.material]
        kt = np.maximum(kt, np.maximum(own, own_s))
        kr = np.maximum(kr, own_s * s.radius**2)
        free = s.clump < 0
        dt = math.inf
        if np.any(free):
            dt = min(
                float(np.min(np.sqrt(s.mass[free] / kt[free]))),
                float(np.min(np.sqrt(s.inertia[free] / kr[free]))),
            )
        for c in range(s.n_clumps):
            mem = s.clump_members[s.clump_ptr[c] : s.clump_ptr[c + 1]]
            off2 = s.clump_dx[s.clump_ptr[c] : s.clump_ptr[c + 1]] ** 2 + (
                s.clump_dy[s.clump_ptr[c] : s.clump_ptr[c + 1]] ** 2
            )
            ktc = float(np.sum(kt[mem]))
            krc = float(np.sum(kr[mem] + kt[mem] * off2))
            dt = min(dt, math.sqrt(s.clump_mass[c] / ktc), math.sqrt(s.clump_inertia[c] / krc))
        return dt

    def contact_source(self, *, copy: bool = False) -> ContactSource:
        """The arrays :func:`contacts_table` reads (views; ``copy=True``: a frozen copy, cheap
        beside building the table, for a table wanted later, e.g. at the stress peak)."""
        s = self.state
        npairs, nwc = int(self._iv[L.IV_NPAIRS]), int(self._iv[L.IV_NWC])
        p, o, w = self._pairs, self._bond_out, self._wc
        src = ContactSource(
            s.x, s.y, s.radius, p["pi"][:npairs], p["pj"][:npairs], p["fx"][:npairs],
            p["fy"][:npairs], s.bond_i, s.bond_j, s.bond_state, o["fx"], o["fy"], w["d"][:nwc],
            w["w"][:nwc], w["fx"][:nwc], w["fy"][:nwc],
        )  # fmt: skip
        return ContactSource(*(a.copy() for a in src)) if copy else src

    def contacts(self) -> dict[str, np.ndarray]:
        """Active contacts (touching or bonded), one row per disc pair and per disc-wall contact
        (:func:`contacts_table` of :meth:`contact_source`)."""
        return contacts_table(self.contact_source())

    def crack_counts(self) -> tuple[int, int]:
        """Cumulative (tensile, shear) bond breaks."""
        st = self.state.bond_state
        return int(np.sum(st == 1)), int(np.sum(st == 2))


class ContactSource(NamedTuple):
    """Arrays from which :func:`contacts_table` builds the contacts table (pairs trimmed to
    the neighbour list, wall contacts to the disc-wall list)."""

    x: F64
    y: F64
    r: F64
    pi: I64
    pj: I64
    pfx: F64
    pfy: F64
    bond_i: I64
    bond_j: I64
    bond_state: I64
    bfx: F64
    bfy: F64
    wd: I64
    ww: I64
    wfx: F64
    wfy: F64


def contacts_table(src: ContactSource) -> dict[str, np.ndarray]:
    """Active contacts (touching or bonded), one row per disc pair and per disc-wall contact.

    Columns: i, j (disc pairs: i < j; walls: j = −1 − wall), fx, fy (total force, linear +
    bond, on body i [N]: on the disc i from disc j, or from the wall; for a compressed pair
    it points from j to i), cx, cy (contact point [m]), bonded (bool). The force on j is
    the negative (Newton's third law).
    """
    x, y, r = src.x, src.y, src.r
    n = x.shape[0]
    pi, pj = src.pi, src.pj
    pf = np.stack([src.pfx, src.pfy], axis=1)
    ib = np.flatnonzero(src.bond_state == BOND_INTACT)
    bf = np.stack([src.bfx[ib], src.bfy[ib]], axis=1)
    touch = r[pi] + r[pj] - np.hypot(x[pj] - x[pi], y[pj] - y[pi]) > 0
    keys_p = pi[touch] * n + pj[touch]
    keys_b = src.bond_i[ib] * n + src.bond_j[ib]
    keys, inv = np.unique(np.concatenate([keys_p, keys_b]), return_inverse=True)
    f = np.zeros((keys.shape[0], 2))
    np.add.at(f, inv, np.concatenate([pf[touch], bf]))
    bonded = np.zeros(keys.shape[0], dtype=bool)
    bonded[inv[keys_p.shape[0] :]] = True
    i, j = keys // n, keys % n
    dx, dy = x[j] - x[i], y[j] - y[i]
    d = np.hypot(dx, dy)
    a = (r[i] + 0.5 * (d - r[i] - r[j])) / d
    cx, cy = x[i] + a * dx, y[i] + a * dy
    wt = (src.wfx != 0) | (src.wfy != 0)
    wd, ww = src.wd[wt], src.ww[wt]
    fwx, fwy = src.wfx[wt], src.wfy[wt]
    fm = np.hypot(fwx, fwy)
    # contact point on the disc surface toward the wall (approx. along −force direction)
    ux, uy = -fwx / np.where(fm > 0, fm, 1), -fwy / np.where(fm > 0, fm, 1)
    wcx, wcy = x[wd] + r[wd] * ux, y[wd] + r[wd] * uy
    return {
        "i": np.concatenate([i, wd]).astype(np.int64),
        "j": np.concatenate([j, -1 - ww]).astype(np.int64),
        "fx": np.concatenate([-f[:, 0], fwx]),  # kernels store pair forces on j
        "fy": np.concatenate([-f[:, 1], fwy]),
        "cx": np.concatenate([cx, wcx]),
        "cy": np.concatenate([cy, wcy]),
        "bonded": np.concatenate([bonded, np.zeros(wd.shape[0], dtype=bool)]),
    }
