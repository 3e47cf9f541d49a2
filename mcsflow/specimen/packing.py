"""Dense packing in the vessel (Potyondy & Cundall genesis, steps 1-3 and the final relaxation).

Stages 1-3 on the built-in genesis DEM (:mod:`mcsflow.specimen.relax`; frictionless walls and
discs, rigid crystals, local damping), stage 4 on the engine:

1. **radius growth**: sand discs placed at reduced radii f·R grow linearly to R over
   ``growth_steps`` steps with the walls fixed at the vessel, so the porosity reaches the target
   (the radii come from the PSD such that Σ π R² = (1 − n_2d) A_box); then cycle until the
   kinetic-energy ratio falls below the limit (or ``settle_steps``);
2. **isotropic stress** by local radius scaling with the walls fixed
   (:meth:`GenesisPacker.install_stress`, ``radius_servo``): per cell of the box the sand radii
   are scaled until the cell's contact pressure is σ0 (``isotropic_stress``); with
   ``radius_servo=False`` each of the four walls is servo-controlled to σ0 instead, until the mean
   wall stress of both directions is within ``stress_tolerance`` of σ0 (a wall moves at most
   ``servo_strain_per_step`` × the shorter box side per step);
3. **floaters**: sand discs with fewer than ``min_contacts`` contacts are grown just enough to
   touch their ``min_contacts``-th nearest neighbour (if that needs at most
   ``floater_max_growth`` of the radius), then the radius servo runs again (or the wall servo
   cycles; ``floater_rounds`` times); with the wall servo, cycling goes on for the rest of the
   ``max_steps`` budget;
4. **relaxation** with friction, on the engine: :mod:`mcsflow.specimen.settle` (the
   frictionless packing has no static equilibrium at σ0, see there).

Free discs without contacts (rattlers) get their velocity zeroed at every check (local damping
cannot slow a force-free disc).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

from mcsflow.specimen import relax

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class PackingParams:
    """Numbers of the packing procedure (SI)."""

    isotropic_stress: float = 5.0e4
    stress_tolerance: float = 0.5
    min_contacts: int = 3
    max_steps: int = 200_000
    ke_ratio: float = 1.0e-4
    unbalanced_ratio: float = 1.0e-2
    damping: float = 0.7
    growth_steps: int = 3000
    settle_steps: int = 3000
    servo_gain: float = 0.3
    servo_strain_per_step: float = 4.0e-6
    floater_max_growth: float = 0.1
    floater_rounds: int = 2
    check_every: int = 200
    skin_ratio: float = 1.0
    timestep_factor: float = 0.3
    radius_servo: bool = True
    radius_servo_gain: float = 0.5
    radius_servo_tolerance: float = 0.2
    radius_servo_cell: float = 12.0


@dataclass(slots=True)
class PackingResult:
    """Packed positions and radii, the vessel walls and what the procedure measured."""

    x: F64
    y: F64
    radius: F64
    walls: F64
    contacts: I64
    stats: dict[str, Any] = field(default_factory=dict)


@njit(cache=True)
def _floater_growth(
    cand: I64, x: F64, y: F64, r: F64, ptr: I64, idx: I64, k_need: int, max_growth: float, out: F64
) -> int:
    """Radius increase [m] that makes each candidate touch its ``k_need``-th nearest neighbour
    surface (0 where more than ``max_growth`` × r would be needed); returns how many grow."""
    grown = 0
    for q in range(cand.size):
        i = cand[q]
        m = ptr[i + 1] - ptr[i]
        out[q] = 0.0
        if m < k_need:
            continue
        gaps = np.empty(m)
        for t in range(m):
            j = idx[ptr[i] + t]
            gaps[t] = math.sqrt((x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2) - r[i] - r[j]
        gaps.sort()
        need = gaps[k_need - 1] + 1e-6 * r[i]
        if 0.0 < need <= max_growth * r[i]:
            out[q] = need
            grown += 1
    return grown


def _smooth(a: F64) -> F64:
    """Mean of each cell of a 2-D grid and its (up to 8) neighbours (edges replicate)."""
    pad = np.pad(a, 1, mode="edge")
    ny, nx = a.shape
    return sum(pad[dy : dy + ny, dx : dx + nx] for dy in range(3) for dx in range(3)) / 9.0


def _bilinear(a: F64, x: F64, y: F64, x0: float, y0: float, cw: float, ch: float) -> F64:
    """Cell-centred grid ``a`` (ny, nx) interpolated bilinearly at the points (x, y)."""
    ny, nx = a.shape
    u = np.clip((x - x0) / cw - 0.5, 0.0, nx - 1.0)
    v = np.clip((y - y0) / ch - 0.5, 0.0, ny - 1.0)
    i0 = np.minimum(u.astype(np.int64), max(nx - 2, 0))
    j0 = np.minimum(v.astype(np.int64), max(ny - 2, 0))
    i1, j1 = np.minimum(i0 + 1, nx - 1), np.minimum(j0 + 1, ny - 1)
    fu, fv = u - i0, v - j0
    return (
        a[j0, i0] * (1 - fu) * (1 - fv)
        + a[j0, i1] * fu * (1 - fv)
        + a[j1, i0] * (1 - fu) * fv
        + a[j1, i1] * fu * fv
    )


class GenesisPacker:
    """State of the genesis DEM: ``n_free`` sand discs first, then the crystal seeds."""

    def __init__(
        self,
        sand_x: F64,
        sand_y: F64,
        sand_r0: F64,
        sand_density: float,
        seed_x: F64,
        seed_y: F64,
        seed_r: float,
        seed_crystal: I64,
        calcite_density: float,
        width: float,
        height: float,
        emod: F64,
        e_wall: float,
        params: PackingParams,
    ) -> None:
        ns, nq = sand_x.size, seed_x.size
        self.p = params
        self.n_free = ns
        self.x = np.concatenate([sand_x, seed_x]).astype(np.float64)
        self.y = np.concatenate([sand_y, seed_y]).astype(np.float64)
        self.r = np.concatenate([sand_r0, np.full(nq, seed_r)]).astype(np.float64)
        self.mat = np.concatenate([np.zeros(ns, np.int64), np.ones(nq, np.int64)])
        self.clump = np.concatenate([np.full(ns, -1, np.int64), seed_crystal.astype(np.int64)])
        n = ns + nq
        self.vx, self.vy = np.zeros(n), np.zeros(n)
        self.fx, self.fy = np.zeros(n), np.zeros(n)
        self.ncont = np.zeros(n, np.int64)
        self.emod = np.ascontiguousarray(emod, dtype=np.float64)
        self.e_wall = float(e_wall)
        self.walls = np.array([0.0, width, 0.0, height])
        # clumps (seeds are grouped by crystal already)
        nc = int(seed_crystal.max()) + 1 if nq else 0
        counts = np.bincount(seed_crystal, minlength=nc) if nq else np.zeros(0, np.int64)
        self.cptr = np.zeros(nc + 1, np.int64)
        np.cumsum(counts, out=self.cptr[1:])
        order = np.argsort(seed_crystal, kind="stable") if nq else np.zeros(0, np.int64)
        self.cmem = (ns + order).astype(np.int64)
        m_seed = calcite_density * math.pi * seed_r**2
        self.cmass = counts * m_seed
        sx, sy = self.x[self.cmem], self.y[self.cmem]
        cid = seed_crystal[order]
        self.cx = np.bincount(cid, sx, minlength=nc) / np.maximum(counts, 1)
        self.cy = np.bincount(cid, sy, minlength=nc) / np.maximum(counts, 1)
        self.cdx = sx - self.cx[cid]
        self.cdy = sy - self.cy[cid]
        self.cinertia = np.bincount(
            cid, m_seed * (0.5 * seed_r**2 + self.cdx**2 + self.cdy**2), minlength=nc
        ).astype(np.float64)
        self.cth = np.zeros(nc)
        self.cvx, self.cvy, self.com = np.zeros(nc), np.zeros(nc), np.zeros(nc)
        self.cfx, self.cfy, self.ctq = np.zeros(nc), np.zeros(nc), np.zeros(nc)
        # genesis masses (density scaling, see relax module)
        self.sand_density = sand_density
        self.r_med = float(np.median(sand_r0)) if ns else seed_r
        self.set_masses()
        self.dr = np.zeros(n)
        self.grow_left = np.zeros(1, np.int64)
        self.servo = np.zeros(4)
        self.wload = np.zeros(8)
        self.steps = 0
        self.rebuilds = 0
        e_max = float(max(self.emod.max(), 2.0 * self.e_wall))
        self.dt = params.timestep_factor * math.sqrt(self.m_ref / e_max)
        self.rebuild()

    # ------------------------------------------------------------------ helpers
    def set_masses(self) -> None:
        """Genesis masses of the free discs: max(ρ π r², m_ref), m_ref at the median radius.

        (Masses ∝ r, which give every disc about the same critical step, relax ~2× faster at a
        fixed stress but let the frictionless packing compact further in the same step budget:
        interior porosity 0.128 instead of 0.133 at scale 0.1; see docs/specimen.md.)"""
        self.m_ref = self.sand_density * math.pi * self.r_med**2
        real = self.sand_density * math.pi * self.r[: self.n_free] ** 2
        self.mass = np.maximum(real, self.m_ref)

    @property
    def skin(self) -> float:
        """Verlet skin [m]."""
        return self.p.skin_ratio * self.r_med

    def rebuild(self) -> None:
        """Rebuild the neighbour list and the wall candidate list."""
        s = self.skin
        pad = 4.0 * s
        w = self.walls
        self.ptr, self.idx = relax.neighbour_list(
            self.x, self.y, self.r, self.clump, s, w[0] - pad, w[2] - pad, w[1] + pad, w[3] + pad
        )
        near = (
            (self.x - self.r < w[0] + s)
            | (self.x + self.r > w[1] - s)
            | (self.y - self.r < w[2] + s)
            | (self.y + self.r > w[3] - s)
        )
        self.wcand = np.flatnonzero(near).astype(np.int64)
        self.x_ref, self.y_ref, self.r_ref = self.x.copy(), self.y.copy(), self.r.copy()
        self.walls_ref = self.walls.copy()
        self.rebuilds += 1

    def run(self, nsteps: int) -> None:
        """Advance ``nsteps`` steps (rebuilding the neighbour list as needed)."""
        left = nsteps
        while left > 0:
            status, done = relax.run_block(
                left, self.n_free, self.x, self.y, self.r, self.dr, self.grow_left,
                self.vx, self.vy, self.fx, self.fy, self.ncont, self.mass, self.mat,
                self.emod, self.e_wall, self.ptr, self.idx, self.wcand, self.walls,
                self.servo, self.wload, self.cptr, self.cmem, self.cx, self.cy, self.cth,
                self.cvx, self.cvy, self.com, self.cmass, self.cinertia, self.cdx, self.cdy,
                self.cfx, self.cfy, self.ctq, self.p.damping, self.dt,
                self.x_ref, self.y_ref, self.r_ref, self.walls_ref, self.skin,
            )  # fmt: skip
            left -= done
            self.steps += done
            if status == relax.STATUS_REBUILD:
                self.rebuild()

    def measures(self) -> dict[str, float]:
        """KE ratio, unbalanced-force ratio, wall stresses [Pa] and porosity of the state."""
        ke, se, unb, fmean, nct = relax.energies(
            self.n_free, self.x, self.y, self.r, self.vx, self.vy, self.fx, self.fy,
            self.mass, self.mat, self.emod, self.ptr, self.idx, self.cvx, self.cvy,
            self.com, self.cmass, self.cinertia, self.cfx, self.cfy,
        )  # fmt: skip
        w = self.walls
        lx, ly = w[1] - w[0], w[3] - w[2]
        relax.wall_loads(self.x, self.y, self.r, self.wcand, w, self.e_wall, self.wload)
        sx = 0.5 * (self.wload[0] + self.wload[1]) / ly
        sy = 0.5 * (self.wload[2] + self.wload[3]) / lx
        return {
            "ke_ratio": ke / se if se > 0 else math.inf,
            "unbalanced_ratio": unb / fmean if fmean > 0 else math.inf,
            "stress_x": float(sx),
            "stress_y": float(sy),
            "porosity": self.porosity(),
            "contacts": float(nct),
        }

    def contact_pressure(self, frac: float = 1.0) -> tuple[float, float]:
        """(mean pressure of the disc-disc contact forces [Pa], mean relative overlap [1]) in the
        centred window of ``frac`` × the box sides (:func:`relax.pair_stress`)."""
        w = self.walls
        cx, cy = 0.5 * (w[0] + w[1]), 0.5 * (w[2] + w[3])
        hx, hy = 0.5 * frac * (w[1] - w[0]), 0.5 * frac * (w[3] - w[2])
        win = np.array([cx - hx, cx + hx, cy - hy, cy + hy])
        fd, eps, n = relax.pair_stress(
            self.x, self.y, self.r, self.mat, self.emod, self.ptr, self.idx, win
        )
        return fd / (8.0 * hx * hy), eps / max(n, 1)

    def porosity(self) -> float:
        """1 − (Σ π r² of all discs) / (current wall box area) [1] (PFC convention)."""
        w = self.walls
        return float(1.0 - math.pi * np.sum(self.r**2) / ((w[1] - w[0]) * (w[3] - w[2])))

    def cycle_until(self, max_steps: int, *, stress: bool, ke_only: bool = False) -> int:
        """Cycle in chunks of ``check_every`` until the limits hold; returns steps used."""
        used = 0
        p = self.p
        while used < max_steps:
            chunk = min(p.check_every, max_steps - used)
            self.run(chunk)
            used += chunk
            self.stop_rattlers()
            m = self.measures()
            ok = m["ke_ratio"] < p.ke_ratio
            if not ke_only:
                ok = ok and m["unbalanced_ratio"] < p.unbalanced_ratio
            if stress:
                s0 = p.isotropic_stress
                ok = ok and all(
                    abs(m[k] - s0) <= p.stress_tolerance * s0 for k in ("stress_x", "stress_y")
                )
            if ok:
                break
        return used

    def stop_rattlers(self) -> int:
        """Zero the velocity of free discs without any contact; returns how many.

        Local damping acts on the unbalanced force only, so a disc flying free in its cage keeps
        its speed for ever; in a quasi-static genesis its kinetic energy is meaningless (PFC
        genesis scripts reset such velocities the same way)."""
        nf = self.n_free
        w = self.walls
        x, y, r = self.x[:nf], self.y[:nf], self.r[:nf]
        touching_wall = (x - r < w[0]) | (x + r > w[1]) | (y - r < w[2]) | (y + r > w[3])
        idle = np.flatnonzero((self.ncont[:nf] == 0) & ~touching_wall)
        self.vx[idle] = 0.0
        self.vy[idle] = 0.0
        return int(idle.size)

    # ------------------------------------------------------------------ procedure
    def grow(self, r_final: F64) -> None:
        """Stage 1: grow the free discs linearly to ``r_final`` over ``growth_steps`` steps."""
        g = max(1, self.p.growth_steps)
        self.dr[: self.n_free] = (r_final - self.r[: self.n_free]) / g
        self.grow_left[0] = g
        self.run(g)
        self.r[: self.n_free] = r_final  # remove round-off of the linear growth
        self.dr[:] = 0.0
        self.set_masses()
        self.rebuild()

    def install_stress(self, max_steps: int, lead: int = 0) -> dict[str, float]:
        """Stage 2 (and after each floater round): local radius servo to σ0, walls fixed
        (Potyondy & Cundall's radius scaling, applied per region).

        The box is cut into cells of ``radius_servo_cell`` median sand diameters. In each, the
        contact pressure p_c = Σ f·d / 2A of its disc-disc pairs (smoothed over the cell and its
        8 neighbours) is about proportional to the mean relative overlap ε_c, and scaling the
        radii there by (1 − a_c) lowers ε_c by about a_c; each update takes
        a_c = g ε_c (1 − σ0/p_c) (g = ``radius_servo_gain``, clipped to [−g ε̄, g ε_c], ε̄ the
        box mean), interpolates a bilinearly to the sand disc centres, scales, and cycles
        ``check_every`` steps. ``lead`` steps are cycled before the first update (the
        concentrated overlaps of grown floaters spread first; measured at once they make the
        servo undershoot). Done when the box pressure is within ``radius_servo_tolerance`` σ0 of
        σ0 and 90 % of the cells within twice that, or after ``max_steps``.

        Unlike moving the walls, this lowers the stress everywhere at once: at scale 1 the wall
        servo alone left the interior at 7× σ0 (centre 11×), because the stress has to diffuse
        out through ~300 layers of discs (docs/specimen.md). Sand radii change by ~0.3 %, far
        below the PSD's resolution."""
        p = self.p
        s0 = p.isotropic_stress
        nf = self.n_free
        w = self.walls
        lx, ly = w[1] - w[0], w[3] - w[2]
        size = p.radius_servo_cell * 2.0 * self.r_med
        ncx, ncy = max(1, int(lx / size)), max(1, int(ly / size))
        cw, ch = lx / ncx, ly / ncy
        fd = np.zeros((ncy, ncx))
        ep = np.zeros((ncy, ncx))
        cnt = np.zeros((ncy, ncx))
        used = 0
        if lead > 0:  # let concentrated overlaps (grown floaters) spread before measuring
            used = min(lead, max_steps)
            self.run(used)
            self.stop_rattlers()
        updates = 0
        spread = math.inf
        while used < max_steps:
            relax.cell_stress(
                self.x, self.y, self.r, self.mat, self.emod, self.ptr, self.idx,
                w[0], w[2], cw, ch, fd, ep, cnt,
            )  # fmt: skip
            pr = float(fd.sum() / (2.0 * lx * ly))
            pc = _smooth(fd) / (2.0 * cw * ch)
            spread = float(np.quantile(np.abs(pc - s0), 0.9) / s0)
            if (
                abs(pr - s0) <= p.radius_servo_tolerance * s0
                and spread <= 2.0 * p.radius_servo_tolerance
            ):
                break
            eps_c = _smooth(ep) / np.maximum(_smooth(cnt), 1.0)
            eps_bar = float(ep.sum() / max(cnt.sum(), 1.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                a = np.where(pc > 0.0, p.radius_servo_gain * eps_c * (1.0 - s0 / pc), -np.inf)
            a = np.clip(a, -p.radius_servo_gain * eps_bar, p.radius_servo_gain * eps_c)
            self.r[:nf] *= 1.0 - _bilinear(a, self.x[:nf], self.y[:nf], w[0], w[2], cw, ch)
            self.rebuild()
            chunk = min(p.check_every, max_steps - used)
            self.run(chunk)
            used += chunk
            updates += 1
            self.stop_rattlers()
        pr, eps = self.contact_pressure()
        m = self.measures()
        m.update(
            contact_pressure=pr,
            contact_pressure_centre=self.contact_pressure(0.5)[0],
            cell_spread=spread,
            mean_overlap=eps,
            steps=float(used),
            updates=float(updates),
            cells=float(ncx * ncy),
        )
        return m

    def servo_on(self) -> None:
        """Switch the four-wall stress servo on at the isotropic stress."""
        p = self.p
        w = self.walls
        side = min(w[1] - w[0], w[3] - w[2])
        v_max = p.servo_strain_per_step * side / self.dt
        self.servo[:] = (1.0, p.isotropic_stress, p.servo_gain, v_max)

    def fix_floaters(self) -> tuple[int, int]:
        """Stage 3 (one round): grow floaters; returns (floaters before, discs grown)."""
        nf = self.n_free
        cand = np.flatnonzero(self.ncont[:nf] < self.p.min_contacts).astype(np.int64)
        if cand.size == 0:
            return 0, 0
        out = np.zeros(cand.size)
        grown = _floater_growth(
            cand, self.x, self.y, self.r, self.ptr, self.idx,
            self.p.min_contacts, self.p.floater_max_growth, out,
        )  # fmt: skip
        self.r[cand] += out
        self.rebuild()
        return int(cand.size), int(grown)


def count_histogram(counts: I64, upto: int = 8) -> list[int]:
    """How many entries of ``counts`` are 0, 1, …, ``upto`` − 1 and ≥ ``upto``."""
    return [int(v) for v in np.bincount(np.minimum(counts, upto), minlength=upto + 1)]


def contact_histogram(packer: GenesisPacker, upto: int = 8) -> list[int]:
    """Sand discs with 0, 1, …, ``upto`` − 1 and ≥ ``upto`` contacts (discs and walls)."""
    return count_histogram(packer.ncont[: packer.n_free], upto)


def pack(packer: GenesisPacker, r_final: F64) -> PackingResult:
    """Run the frictionless stages 1-3 on ``packer`` (sand radii grow to ``r_final``).

    The final relaxation (stage 4) is :func:`mcsflow.specimen.settle.settle` on the engine, with
    friction; ``stats["handoff"]`` is the state handed over to it. With ``radius_servo`` (default)
    stage 2 is :meth:`GenesisPacker.install_stress` (local radius scaling, walls fixed), also
    after each floater round; without it, the four-wall servo, and frictionless cycling with it
    for the rest of the ``max_steps`` budget."""
    p = packer.p
    stats: dict[str, Any] = {}
    budget = p.max_steps
    packer.grow(r_final)
    budget -= p.growth_steps
    used = packer.cycle_until(min(p.settle_steps, max(budget, 0)), stress=False, ke_only=True)
    budget -= used
    stats["after_growth"] = packer.measures()
    rs: list[dict[str, float]] = []
    if p.radius_servo:
        rs.append(packer.install_stress(max(budget // 4, p.check_every)))
        budget -= int(rs[-1]["steps"])
    else:
        packer.servo_on()
        budget -= packer.cycle_until(max(budget // 2, p.check_every), stress=True, ke_only=True)
    stats["after_servo"] = packer.measures()
    floaters: list[dict[str, int]] = []
    stats["contacts_before_floaters"] = contact_histogram(packer)
    for _ in range(p.floater_rounds):
        hist = contact_histogram(packer)
        before, grown = packer.fix_floaters()
        floaters.append({"floaters": before, "grown": grown, "histogram": hist})
        if grown == 0:
            break
        # the grown floaters raise the pressure wherever they are: relieve it the same way
        if p.radius_servo:
            rs.append(
                packer.install_stress(max(budget // 3, p.check_every), lead=5 * p.check_every)
            )
            budget -= int(rs[-1]["steps"])
        else:
            budget -= packer.cycle_until(max(budget // 4, p.check_every), stress=True, ke_only=True)
    stats["floater_rounds"] = floaters
    if rs:
        stats["radius_servo"] = rs
    stats["after_floaters"] = packer.measures()
    stats["contacts_after_floaters"] = contact_histogram(packer)
    if not p.radius_servo:
        # wall servo only: frictionless cycling with the servo for the rest of the budget (the
        # packing creeps, but the further it has settled, the smaller the imbalance stage 4
        # inherits; scale 0.3: without it the wall stress rose 45 → 130 kPa in stage 4)
        packer.cycle_until(max(budget, p.check_every), stress=True)
    stats["handoff"] = packer.measures()
    stats["handoff"]["contact_pressure"] = packer.contact_pressure()[0]
    stats["handoff"]["contact_pressure_centre"] = packer.contact_pressure(0.5)[0]
    stats["steps"] = packer.steps
    stats["rebuilds"] = packer.rebuilds
    stats["timestep"] = packer.dt
    return PackingResult(
        x=packer.x.copy(),
        y=packer.y.copy(),
        radius=packer.r.copy(),
        walls=packer.walls.copy(),
        contacts=packer.ncont.copy(),
        stats=stats,
    )
