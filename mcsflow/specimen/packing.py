"""Dense packing in the vessel (Potyondy & Cundall genesis, steps 1-3 and the final relaxation).

Every stage runs on the engine (:class:`mcsflow.engine.Simulation`). Stages 1-3 with its
quasi-static controls (:mod:`mcsflow.engine.quasistatic`): frictionless walls and discs
(``set_friction(0)``), scaled sand masses, rigid crystals (engine clumps), local damping, radius
growth and the wall servo inside the compiled step loop; stage 4 with friction:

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

from mcsflow.materials import MaterialTable
from mcsflow.specimen.settle import add_vessel_walls, pair_stresses, vessel_box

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


def floater_growth(
    cand: I64, i: I64, j: I64, gap: F64, r: F64, k_need: int, max_growth: float
) -> F64:
    """Radius increase [m] that makes each candidate disc touch its ``k_need``-th nearest
    neighbour surface, 0 where more than ``max_growth`` × its radius would be needed.

    (i, j, gap): the disc pairs of the engine's pair search with their surface gaps [m]; every
    pair with gap < ``max_growth`` · r must be among them."""
    disc = np.concatenate([i, j])
    g = np.concatenate([gap, gap])
    mine = np.zeros(r.size, dtype=bool)
    mine[cand] = True
    keep = mine[disc]
    disc, g = disc[keep], g[keep]
    order = np.lexsort((g, disc))
    disc, g = disc[order], g[order]
    first = np.searchsorted(disc, cand)
    have = np.searchsorted(disc, cand, side="right") - first
    out = np.zeros(cand.size)
    ok = have >= k_need
    need = g[first[ok] + k_need - 1] + 1e-6 * r[cand[ok]]
    out[ok] = np.where((need > 0.0) & (need <= max_growth * r[cand[ok]]), need, 0.0)
    return out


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
    """Genesis on the engine: ``n_free`` sand discs first, then the crystal seeds (rigid clumps
    of the engine), four vessel walls; contacts frictionless (:meth:`Simulation.set_friction`),
    sand masses scaled (:meth:`Simulation.set_masses`). ``sim`` is the running model."""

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
        table: MaterialTable,
        params: PackingParams,
        threads: int = 0,
    ) -> None:
        from mcsflow.engine import DemState, Simulation

        ns, nq = sand_x.size, seed_x.size
        self.p = params
        self.n_free = ns
        x = np.concatenate([sand_x, seed_x]).astype(np.float64)
        y = np.concatenate([sand_y, seed_y]).astype(np.float64)
        r = np.concatenate([sand_r0, np.full(nq, seed_r)]).astype(np.float64)
        mat = np.concatenate([np.zeros(ns, np.int64), np.ones(nq, np.int64)])
        clump = np.concatenate([np.full(ns, -1, np.int64), seed_crystal.astype(np.int64)])
        rho = np.where(mat == 0, sand_density, calcite_density).astype(np.float64)
        st = DemState.from_arrays(x, y, r, rho, mat, clump)
        add_vessel_walls(st, 0.0, width, 0.0, height)
        self.sand_density = sand_density
        self.r_med = float(np.median(sand_r0)) if ns else seed_r
        self.sim = Simulation(
            st, table, damping=params.damping, threads=threads, taps=False, skin=self.skin
        )
        self.sim.set_friction(0.0)
        self.state = st
        self.set_masses()
        emod = table.column("emod")
        e_max = float(max(emod[:3].max(), 2.0 * emod[3]))
        self.sim.dt = params.timestep_factor * math.sqrt(self.m_ref / e_max)
        self.ncont = np.zeros(x.size, np.int64)
        self.servo = False

    # ------------------------------------------------------------------ helpers
    # read-only views of the running model, one documented property per quantity
    @property
    def x(self) -> F64:
        """Disc x [m] (the engine's array)."""
        return self.state.x

    @property
    def y(self) -> F64:
        """Disc y [m] (the engine's array)."""
        return self.state.y

    @property
    def r(self) -> F64:
        """Disc radii [m] (the engine's array)."""
        return self.state.radius

    @property
    def walls(self) -> F64:
        """(x_left, x_right, y_bottom, y_top) [m] of the vessel walls."""
        return np.array(vessel_box(self.sim))

    @property
    def dt(self) -> float:
        """Time step [s]."""
        return self.sim.dt

    @property
    def steps(self) -> int:
        """Steps cycled so far."""
        return self.sim.step

    @property
    def rebuilds(self) -> int:
        """Neighbour-list rebuilds so far."""
        return self.sim.n_rebuilds

    def set_masses(self) -> None:
        """Genesis masses of the free discs: max(ρ π r², m_ref), m_ref at the median radius
        of the placement (density scaling; clumps keep their real mass and inertia).

        (Masses ∝ r, which give every disc about the same critical step, relax ~2× faster at a
        fixed stress but let the frictionless packing compact further in the same step budget:
        interior porosity 0.128 instead of 0.133 at scale 0.1; see docs/specimen.md.)"""
        self.m_ref = self.sand_density * math.pi * self.r_med**2
        m = self.sand_density * math.pi * self.r**2
        m[: self.n_free] = np.maximum(m[: self.n_free], self.m_ref)
        self.sim.set_masses(m)

    @property
    def skin(self) -> float:
        """Verlet skin [m]."""
        return self.p.skin_ratio * self.r_med

    def set_radii(self, r: F64) -> None:
        """New disc radii [m] (masses kept); the engine rebuilds its neighbour list."""
        self.sim.set_radii(r, keep_mass=True)

    def run(self, nsteps: int) -> None:
        """Advance ``nsteps`` steps on the engine."""
        self.sim.run(nsteps)

    def measures(self) -> dict[str, float]:
        """KE ratio, unbalanced-force ratio, wall stresses [Pa] and porosity of the state.

        KE ratio: kinetic energy of the free discs and clumps / elastic energy of the disc-disc
        contacts; unbalanced ratio: mean |F| over free discs and clumps / mean disc-disc contact
        force (:meth:`Simulation.balance`). Refreshes ``ncont``."""
        b, self.ncont = self.sim.balance()
        return self._measures(b)

    def _measures(self, b: dict[str, float]) -> dict[str, float]:
        sx, sy = pair_stresses(self.sim)
        se, fm = b["strain_energy"], b["contact_force"]
        return {
            "ke_ratio": b["kinetic_energy"] / se if se > 0 else math.inf,
            "unbalanced_ratio": b["unbalanced_force"] / fm if fm > 0 else math.inf,
            "stress_x": sx,
            "stress_y": sy,
            "porosity": self.porosity(),
            "contacts": float(b["disc_contacts"]),
        }

    def contact_pressure(self, frac: float = 1.0) -> tuple[float, float]:
        """(mean pressure of the disc-disc contact forces [Pa], mean relative overlap [1]) in the
        centred window of ``frac`` × the box sides (:meth:`Simulation.cell_stress`, one cell)."""
        xl, xr, yb, yt = vessel_box(self.sim)
        cx, cy = 0.5 * (xl + xr), 0.5 * (yb + yt)
        hx, hy = 0.5 * frac * (xr - xl), 0.5 * frac * (yt - yb)
        fd, eps, n = self.sim.cell_stress(cx - hx, cy - hy, 2.0 * hx, 2.0 * hy, 1, 1)
        return float(fd[0, 0]) / (8.0 * hx * hy), float(eps[0, 0]) / max(float(n[0, 0]), 1.0)

    def porosity(self) -> float:
        """1 − (Σ π r² of all discs) / (current wall box area) [1] (PFC convention)."""
        xl, xr, yb, yt = vessel_box(self.sim)
        return float(1.0 - math.pi * np.sum(self.r**2) / ((xr - xl) * (yt - yb)))

    def check(self) -> dict[str, float]:
        """Stop the rattlers (:meth:`stop_rattlers`), then :meth:`measures` of the state."""
        b, self.ncont = self.sim.balance()
        b["kinetic_energy"] -= self._stop_idle()
        return self._measures(b)

    def cycle_until(self, max_steps: int, *, stress: bool, ke_only: bool = False) -> int:
        """Cycle in chunks of ``check_every`` until the limits hold; returns steps used."""
        used = 0
        p = self.p
        while used < max_steps:
            chunk = min(p.check_every, max_steps - used)
            if self.servo:
                self._servo_lengths()
            self.run(chunk)
            used += chunk
            m = self.check()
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

    def _stop_idle(self) -> float:
        """Zero the velocity of free discs with ``ncont`` 0; returns the kinetic energy removed."""
        st = self.state
        idle = np.flatnonzero(self.ncont[: self.n_free] == 0)
        ke = 0.5 * float(np.sum(st.mass[idle] * (st.vx[idle] ** 2 + st.vy[idle] ** 2)))
        ke += 0.5 * float(np.sum(st.inertia[idle] * st.omega[idle] ** 2))
        st.vx[idle] = 0.0
        st.vy[idle] = 0.0
        st.omega[idle] = 0.0
        return ke

    def stop_rattlers(self) -> int:
        """Zero the velocity of free discs without any contact; returns how many.

        Local damping acts on the unbalanced force only, so a disc flying free in its cage keeps
        its speed for ever; in a quasi-static genesis its kinetic energy is meaningless (PFC
        genesis scripts reset such velocities the same way)."""
        _, self.ncont = self.sim.balance()
        self._stop_idle()
        return int(np.sum(self.ncont[: self.n_free] == 0))

    # ------------------------------------------------------------------ procedure
    def grow(self, r_final: F64) -> None:
        """Stage 1: grow the free discs linearly to ``r_final`` over ``growth_steps`` steps
        (inside the engine's step loop, :meth:`Simulation.grow_radii`)."""
        g = max(1, self.p.growth_steps)
        dr = np.zeros(self.r.size)
        dr[: self.n_free] = np.maximum(r_final - self.r[: self.n_free], 0.0) / g
        self.sim.grow_radii(dr, g)
        self.run(g)
        r = self.r.copy()
        r[: self.n_free] = r_final  # remove round-off of the linear growth
        self.set_radii(r)
        self.set_masses()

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
        used = 0
        if lead > 0:  # let concentrated overlaps (grown floaters) spread before measuring
            used = min(lead, max_steps)
            self.run(used)
            self.stop_rattlers()
        updates = 0
        spread = math.inf
        while used < max_steps:
            fd, ep, cnt = self.sim.cell_stress(w[0], w[2], cw, ch, ncx, ncy)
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
            r = self.r.copy()
            r[:nf] *= 1.0 - _bilinear(a, self.x[:nf], self.y[:nf], w[0], w[2], cw, ch)
            self.set_radii(r)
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
        """Switch the four-wall stress servo on at the isotropic stress (inside the engine's
        step loop, :meth:`Simulation.servo_walls`; a wall moves at most
        ``servo_strain_per_step`` × the shorter box side per step)."""
        self.servo = True
        self._servo_lengths()

    def _servo_lengths(self) -> None:
        """(Re)arm the wall servo with the current box sides as the walls' lengths."""
        p = self.p
        xl, xr, yb, yt = vessel_box(self.sim)
        lx, ly = xr - xl, yt - yb
        v_max = p.servo_strain_per_step * min(lx, ly) / self.dt
        self.sim.servo_walls(
            [0, 1, 2, 3], p.isotropic_stress, p.servo_gain, v_max, lengths=[ly, ly, lx, lx]
        )

    def fix_floaters(self) -> tuple[int, int]:
        """Stage 3 (one round): grow floaters; returns (floaters before, discs grown)."""
        nf = self.n_free
        _, self.ncont = self.sim.balance()
        cand = np.flatnonzero(self.ncont[:nf] < self.p.min_contacts).astype(np.int64)
        if cand.size == 0:
            return 0, 0
        mg = self.p.floater_max_growth
        i, j = self.sim.candidate_pairs(rel=mg)
        r = self.r
        gap = np.hypot(self.x[j] - self.x[i], self.y[j] - self.y[i]) - r[i] - r[j]
        out = floater_growth(cand, i, j, gap, r, self.p.min_contacts, mg)
        r_new = r.copy()
        r_new[cand] += out
        self.set_radii(r_new)
        return int(cand.size), int(np.count_nonzero(out))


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
