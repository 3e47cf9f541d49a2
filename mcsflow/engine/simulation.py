"""The stateful engine layer: owns the arrays, runs blocks of steps, hands out cracks and AE taps.

See ``docs/engine.md`` for the model (PFC linear parallel bond, pfc-lpbm-and-ae.md §1), the order
of work inside a step and the checkpoint contract.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from mcsflow.config.engine import EngineConfig
from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.neighbours import pairs_within as _pairs_within
from mcsflow.engine.kernels.step import compute_forces, do_rebuild, run_block
from mcsflow.engine.kernels.taps import relink_taps
from mcsflow.engine.state import BOND_INTACT, DemState, disc_mass_inertia
from mcsflow.errors import RunError
from mcsflow.materials import (
    Material,
    MaterialTable,
    bond_kn,
    contact_class,
    poisson_from_kratio,
    shear_wave_speed,
)

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

CRACK_COLUMNS: tuple[str, ...] = (
    "step", "time", "x", "y", "bond", "disc_i", "disc_j", "mode", "bond_class", "fn", "fs",
    "moment", "radius_i", "radius_j", "shear_wave_speed", "tap_start", "tap_count",
)  # fmt: skip
"""Columns of :meth:`Simulation.drain_cracks` (docs/store-layout.md ``cracks``)."""

TAP_COLUMNS: tuple[str, ...] = (
    "crack", "source", "other", "offset", "fx", "fy", "cx", "cy", "ref_fx", "ref_fy",
)  # fmt: skip
"""Columns of :meth:`Simulation.drain_taps` (docs/store-layout.md ``ae_taps``)."""

_CRACK_DTYPES = {"step": np.int64, "bond": np.int64, "disc_i": np.int64, "disc_j": np.int64,
                 "mode": np.int8, "bond_class": np.int8, "tap_start": np.int64,
                 "tap_count": np.int64}  # fmt: skip
_TAP_DTYPES = {"crack": np.int64, "source": np.int64, "other": np.int64, "offset": np.int32}

_TAP_FIELDS = {
    "c_step": np.int64, "c_bond": np.int64, "c_i": np.int64, "c_j": np.int64,
    "c_mode": np.int64, "c_x": np.float64, "c_y": np.float64, "c_fn": np.float64,
    "c_fs": np.float64, "c_m": np.float64,
    "t_crack": np.int64, "t_source": np.int64, "t_other": np.int64, "t_offset": np.int64,
    "t_fx": np.float64, "t_fy": np.float64, "t_cx": np.float64, "t_cy": np.float64,
    "t_rfx": np.float64, "t_rfy": np.float64,
    "a_crack": np.int64, "a_source": np.int64, "a_other": np.int64, "a_step0": np.int64,
    "a_rfx": np.float64, "a_rfy": np.float64, "a_pair": np.int64, "a_bond": np.int64,
}  # fmt: skip
_PAIR_FIELDS = {"pi": np.int64, "pj": np.int64, "fx": np.float64, "fy": np.float64,
                "ti": np.float64, "tj": np.float64, "in_idx": np.int64}  # fmt: skip
_WC_FIELDS = {"d": np.int64, "w": np.int64, "fx": np.float64, "fy": np.float64,
              "tq": np.float64}  # fmt: skip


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


def _grow(a: np.ndarray, cap: int) -> np.ndarray:
    """Copy of ``a`` with its last axis grown to ``cap`` (zeros appended)."""
    shape = (*a.shape[:-1], cap)
    out = np.zeros(shape, dtype=a.dtype)
    out[..., : a.shape[-1]] = a
    return out


class Simulation:
    """A running 2-D bonded DEM model (discs, clumps, walls, parallel bonds, AE taps).

    Parameters
    ----------
    state: the initial :class:`DemState` (its arrays are owned and updated in place).
    table: contact-class parameters (Table 2) for the linear part and new bonds.
    damping: local damping α [1] (pfc-lpbm-and-ae.md: α = π / (2 Q_s), eq 15).
    dt: time step [s]; default ``safety`` × :meth:`critical_timestep`; refused above critical.
    safety: fraction of the critical step used when ``dt`` is None [1].
    threads: numba threads (0 = all available).
    window_max: W_max, steps of AE tap rows after each crack (offsets 0..W_max).
    skin: Verlet skin [m] (default 0.4 × mean radius).
    gravity: body acceleration (gx, gy) [m/s²].
    taps: record AE taps (cracks are always recorded).
    vmax: a disc faster than this [m/s] (or NaN) stops the run with :class:`RunError`.
    crack_capacity, tap_capacity: initial rows of the kernel's crack and tap buffers (they grow
    on demand; small values only make the Python layer collect more often).
    """

    def __init__(
        self,
        state: DemState,
        table: MaterialTable,
        *,
        damping: float,
        dt: float | None = None,
        safety: float = 0.8,
        threads: int = 0,
        window_max: int = 200,
        skin: float | None = None,
        gravity: tuple[float, float] = (0.0, 0.0),
        taps: bool = True,
        vmax: float = 1.0e3,
        crack_capacity: int = 1024,
        tap_capacity: int = 65536,
        _restore: dict[str, np.ndarray] | None = None,
    ) -> None:
        if not 0.0 <= damping < 1.0:
            raise RunError(f"engine.damping: must be in [0, 1), got {damping}")
        if window_max < 0:
            raise RunError(f"output.ae_window_max: must be >= 0, got {window_max}")
        self.state = state
        self.table = table
        self.threads = int(threads)
        self.safety = float(safety)
        n = state.n_discs
        self._classes = L.Classes(
            np.ascontiguousarray(table.column("emod")),
            np.ascontiguousarray(table.column("kratio")),
            np.ascontiguousarray(table.column("friction")),
        )
        self._iv = np.zeros(L.IV_SIZE, dtype=np.int64)
        self._fp = np.zeros(L.FP_SIZE, dtype=np.float64)
        if skin is None:
            skin = 0.4 * float(np.mean(state.radius)) if n else 1e-3
        self._fp[L.FP_ALPHA] = damping
        self._fp[L.FP_SKIN] = skin
        self._fp[L.FP_GX], self._fp[L.FP_GY] = gravity
        self._fp[L.FP_VMAX] = vmax
        self._iv[L.IV_TAPS_ON] = 1 if taps else 0
        self._iv[L.IV_WMAX] = window_max
        self._pending_cracks: list[dict[str, np.ndarray]] = []
        self._pending_taps: list[dict[str, np.ndarray]] = []
        self._tap_rows_out = 0  # global tap rows handed out so far
        self._crack_rows_out = 0
        if _restore is not None:
            self._restore(_restore)
            return
        self._alloc(n, max(2, crack_capacity), max(8, tap_capacity))
        self._status(self._rebuild())
        if dt is None:
            dt = self.safety * self.critical_timestep()
        self.dt = dt
        with self._threads():
            compute_forces(*self._bundles_forces(), 0.0)

    @classmethod
    def from_config(
        cls,
        state: DemState,
        table: MaterialTable,
        engine: EngineConfig,
        *,
        window_max: int = 200,
        gravity: tuple[float, float] = (0.0, 0.0),
        taps: bool = True,
    ) -> Simulation:
        """A simulation with the ``[engine]`` section's damping (α from Q_s, eq 15), time step
        (or safety factor), skin (``skin_ratio`` × mean radius) and threads; ``window_max`` is
        ``output.ae_window_max``."""
        skin = engine.skin_ratio * float(np.mean(state.radius)) if state.n_discs else None
        return cls(
            state,
            table,
            damping=engine.alpha,
            dt=engine.timestep,
            safety=engine.safety_factor,
            threads=engine.threads,
            window_max=window_max,
            skin=skin,
            gravity=gravity,
            taps=taps,
        )

    # ------------------------------------------------------------------ allocation
    def _alloc(self, n: int, cap_c: int, cap_t: int) -> None:
        s = self.state
        cap_p = max(16, 4 * n)
        self._disc_f = {k: np.zeros(n) for k in ("fx", "fy", "tq")}
        self._disc_f["xref"] = np.full(n, np.inf)
        self._disc_f["yref"] = np.full(n, np.inf)
        self._pairs: dict[str, np.ndarray] = {
            k: np.zeros(cap_p, dtype=dt) for k, dt in _PAIR_FIELDS.items()
        }
        self._pairs["fs"] = np.zeros((2, cap_p))
        self._pairs["ptr"] = np.zeros(n + 1, dtype=np.int64)
        self._pairs["in_ptr"] = np.zeros(n + 1, dtype=np.int64)
        cap_w = 64
        self._wc: dict[str, np.ndarray] = {
            k: np.zeros(cap_w, dtype=dt) for k, dt in _WC_FIELDS.items()
        }
        self._wc["fs"] = np.zeros((2, cap_w))
        self._wc["ptr"] = np.zeros(n + 1, dtype=np.int64)
        self._wall_ref = {
            "xref": np.full(s.n_walls, np.inf),
            "yref": np.full(s.n_walls, np.inf),
        }
        self._bond_hist = {k: np.zeros((2, s.n_bonds)) for k in ("fn", "fs", "m")}
        for k in ("fn", "fs", "m"):
            self._bond_hist[k][0] = getattr(s, f"bond_{k}")
        self._bond_out = {k: np.zeros(s.n_bonds) for k in ("fx", "fy", "ti", "tj")}
        self._bond_out["brk"] = np.zeros(s.n_bonds, dtype=np.int64)
        self._bond_adj()
        cap_a = max(4, cap_t // 16)
        self._taps = {
            k: np.zeros(cap_c if k[0] == "c" else cap_a if k[0] == "a" else cap_t, dtype=dt)
            for k, dt in _TAP_FIELDS.items()
        }

    def _bond_adj(self) -> None:
        s = self.state
        n = s.n_discs
        nb = s.n_bonds
        discs = np.concatenate([s.bond_i, s.bond_j])
        ids = np.concatenate([np.arange(nb), np.arange(nb)]).astype(np.int64)
        order = np.lexsort((ids, discs))
        ptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(discs, minlength=n), out=ptr[1:])
        self._badj_ptr = ptr
        # entry b: the disc is bond_i[b]; entry -1 - b: it is bond_j[b]
        role_j = np.concatenate([np.zeros(nb, dtype=bool), np.ones(nb, dtype=bool)])
        enc = np.where(role_j, -1 - ids, ids)
        self._badj = np.ascontiguousarray(enc[order])

    # ------------------------------------------------------------------ bundles
    def _bundles(self) -> tuple[Any, ...]:
        s = self.state
        f = self._disc_f
        D = L.Discs(
            s.x, s.y, s.theta, s.vx, s.vy, s.omega, s.radius, s.mass, s.inertia, s.material,
            s.clump, f["fx"], f["fy"], f["tq"], f["xref"], f["yref"],
        )  # fmt: skip
        C = L.Clumps(
            s.clump_x, s.clump_y, s.clump_theta, s.clump_vx, s.clump_vy, s.clump_omega,
            s.clump_mass, s.clump_inertia, s.clump_ptr, s.clump_members, s.clump_dx, s.clump_dy,
        )  # fmt: skip
        W = L.Walls(
            s.wall_x0, s.wall_y0, s.wall_x1, s.wall_y1, s.wall_vx, s.wall_vy, s.wall_active,
            self._wall_ref["xref"], self._wall_ref["yref"],
        )  # fmt: skip
        p = self._pairs
        P = L.Pairs(
            p["ptr"], p["pi"], p["pj"], p["fs"], p["fx"], p["fy"], p["ti"], p["tj"],
            p["in_ptr"], p["in_idx"],
        )  # fmt: skip
        w = self._wc
        WC = L.WallC(w["ptr"], w["d"], w["w"], w["fs"], w["fx"], w["fy"], w["tq"])
        h = self._bond_hist
        o = self._bond_out
        B = L.Bonds(
            s.bond_i, s.bond_j, s.bond_class, s.bond_rbar, s.bond_kn, s.bond_ks, s.bond_ten,
            s.bond_coh, self._tanphi, s.bond_beta, h["fn"], h["fs"], h["m"], s.bond_state,
            o["fx"], o["fy"], o["ti"], o["tj"], o["brk"], self._badj_ptr, self._badj,
        )  # fmt: skip
        T = L.Taps(*(self._taps[k] for k in L.Taps._fields))
        return D, C, W, P, WC, B, T

    @property
    def _tanphi(self) -> F64:
        tp = getattr(self, "_tanphi_cache", None)
        if tp is None or tp.shape[0] != self.state.n_bonds:
            tp = np.tan(np.radians(self.state.bond_phi))
            self._tanphi_cache = tp
        return tp

    def _bundles_forces(self) -> tuple[Any, ...]:
        D, _C, W, P, WC, B, _T = self._bundles()
        return D, W, P, WC, B, self._classes, self._iv, self._fp

    def _threads(self) -> _ThreadScope:
        return _ThreadScope(self.threads)

    def _rebuild(self) -> int:
        while True:
            D, _C, W, P, WC, B, T = self._bundles()
            with self._threads():
                st = int(do_rebuild(D, W, P, WC, self._iv, self._fp))
                if st == L.ST_OK:
                    relink_taps(P, WC, B, T, self._iv)
            if st == L.ST_NEED_PAIRS:
                self._grow_pairs(int(self._iv[L.IV_NEED]))
            elif st == L.ST_NEED_WALLC:
                self._grow_wc(int(self._iv[L.IV_NEED]))
            else:
                return st

    def _grow_pairs(self, need: int) -> None:
        cap = int(need * 1.25) + 16
        for k in (*_PAIR_FIELDS, "fs"):
            self._pairs[k] = _grow(self._pairs[k], cap)

    def _grow_wc(self, need: int) -> None:
        cap = int(need * 1.5) + 16
        for k in (*_WC_FIELDS, "fs"):
            self._wc[k] = _grow(self._wc[k], cap)

    def _status(self, st: int) -> None:
        if st == L.ST_RUNAWAY:
            d = int(self._iv[L.IV_BAD_DISC])
            raise RunError(
                f"engine: disc {d} ran away (NaN or speed > {self._fp[L.FP_VMAX]:g} m/s) "
                f"at step {int(self._iv[L.IV_BAD_STEP])}; reduce the time step or check the model"
            )

    # ------------------------------------------------------------------ time
    @property
    def dt(self) -> float:
        """Time step Δt [s]."""
        return float(self._fp[L.FP_DT])

    @dt.setter
    def dt(self, value: float) -> None:
        crit = self.critical_timestep()
        if not (value > 0.0 and math.isfinite(value)):
            raise RunError(f"engine.timestep: must be positive and finite, got {value}")
        if value > crit:
            raise RunError(
                f"engine.timestep: {value:.4g} s is above the critical step {crit:.4g} s"
            )
        self._fp[L.FP_DT] = value

    @property
    def step(self) -> int:
        """Steps completed."""
        return int(self._iv[L.IV_STEP])

    @property
    def time(self) -> float:
        """Simulated time [s] = step × Δt."""
        return self.step * self.dt

    @property
    def damping(self) -> float:
        """Local damping α [1]."""
        return float(self._fp[L.FP_ALPHA])

    @property
    def window_max(self) -> int:
        """W_max [steps] of the AE taps."""
        return int(self._iv[L.IV_WMAX])

    @property
    def n_rebuilds(self) -> int:
        """Neighbour-list rebuilds so far."""
        return int(self._iv[L.IV_REBUILDS])

    # ------------------------------------------------------------------ running
    def run(self, nsteps: int) -> None:
        """Advance ``nsteps`` steps in compiled blocks (buffers grow, never lose a row)."""
        target = self.step + int(nsteps)
        while self.step < target:
            with self._threads():
                st = int(
                    run_block(
                        *self._bundles(), self._classes, self._iv, self._fp, target - self.step
                    )
                )
            if st == L.ST_OK:
                continue
            if st == L.ST_RUNAWAY:
                self._status(st)
            elif st == L.ST_NEED_PAIRS:
                self._grow_pairs(int(self._iv[L.IV_NEED]))
            elif st == L.ST_NEED_WALLC:
                self._grow_wc(int(self._iv[L.IV_NEED]))
            elif st in (L.ST_BUFFERS_FULL, L.ST_NEED_TAPS):
                self._collect()
                self._grow_taps(int(self._iv[L.IV_NEED]) if st == L.ST_NEED_TAPS else 0)
        self._sync_bonds()

    def _grow_taps(self, need: int) -> None:
        t = self._taps
        cap_c = t["c_step"].shape[0]
        cap_a = t["a_crack"].shape[0]
        cap_t = t["t_crack"].shape[0]
        nc, na, nt = (int(self._iv[k]) for k in (L.IV_NCRACK, L.IV_NACT, L.IV_NTAP))
        new_c = cap_c
        while new_c - nc < new_c // 2 or new_c < need:
            new_c *= 2
        new_a = cap_a
        while new_a - na < new_a // 2 or new_a < need:
            new_a *= 2
        new_t = max(cap_t, 4 * new_a)
        while new_t - nt < new_a:
            new_t *= 2
        for k in t:
            cap = new_c if k.startswith("c_") else new_a if k.startswith("a_") else new_t
            if t[k].shape[0] != cap:
                t[k] = _grow(t[k], cap)

    def _sync_bonds(self) -> None:
        p = int(self._iv[L.IV_PARITY])
        s = self.state
        s.bond_fn[:] = self._bond_hist["fn"][p]
        s.bond_fs[:] = self._bond_hist["fs"][p]
        s.bond_m[:] = self._bond_hist["m"][p]

    # ------------------------------------------------------------------ bonds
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
        p = int(self._iv[L.IV_PARITY])
        for name in ("fn", "fs", "m"):
            setattr(s, f"bond_{name}", np.concatenate([getattr(s, f"bond_{name}"), np.zeros(k)]))
            self._bond_hist[name] = _grow(self._bond_hist[name], s.n_bonds)
            self._bond_hist[name][p, start:] = 0.0
        for name in ("fx", "fy", "ti", "tj", "brk"):
            self._bond_out[name] = _grow(self._bond_out[name], s.n_bonds)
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
        self._wall_ref["xref"] = np.append(self._wall_ref["xref"], np.inf)
        self._wall_ref["yref"] = np.append(self._wall_ref["yref"], np.inf)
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
        from mcsflow.engine.kernels.forces import gather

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

    def set_radii(self, radius: npt.ArrayLike) -> None:
        """Set disc radii [m] (shape (n,)), updating mass and inertia; neighbours are rebuilt."""
        s = self.state
        r = np.asarray(radius, dtype=np.float64)
        if r.shape != (s.n_discs,) or np.any(r <= 0):
            raise RunError("set_radii: radii must be positive, shape (n,)")
        s.radius[:] = r
        m, inertia = disc_mass_inertia(s.radius, s.density)
        s.mass[:] = m
        s.inertia[:] = inertia
        self._disc_f["xref"][:] = np.inf
        self._status(self._rebuild())
        with self._threads():
            compute_forces(*self._bundles_forces(), 0.0)

    # ------------------------------------------------------------------ diagnostics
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
        n = s.n_discs
        i, j, touch, _ = self._touching_pairs()
        ib = s.bond_state == BOND_INTACT
        keys = np.concatenate([i[touch] * n + j[touch], s.bond_i[ib] * n + s.bond_j[ib]])
        keys = np.unique(keys)
        cnt = np.bincount(keys // n, minlength=n) + np.bincount(keys % n, minlength=n)
        if walls:
            nwc = int(self._iv[L.IV_NWC])
            fx, fy = self._wc["fx"][:nwc], self._wc["fy"][:nwc]
            d = self._wc["d"][:nwc][(fx != 0) | (fy != 0)]
            cnt = cnt + np.bincount(d, minlength=n)
        return cnt.astype(np.int64)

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
        """Elastic energy in linear springs, wall springs and bonds [J per m]."""
        s = self.state
        p = int(self._iv[L.IV_PARITY])
        i, j, touch, ov = self._touching_pairs()
        cls = s.material[i] + s.material[j]
        emod, kr = self.table.column("emod")[cls], self.table.column("kratio")[cls]
        ri, rj = s.radius[i], s.radius[j]
        kn = 2.0 * np.minimum(ri, rj) * emod / (ri + rj)
        fs = self._pairs["fs"][p, : i.shape[0]]
        e = 0.5 * np.sum(np.where(touch, kn * ov**2 + fs**2 * kr / kn, 0.0))
        nwc = int(self._iv[L.IV_NWC])
        if nwc:
            knw = 2.0 * self.table.column("emod")[3]
            ksw = knw / self.table.column("kratio")[3]
            fx, fy = self._wc["fx"][:nwc], self._wc["fy"][:nwc]
            fsw = self._wc["fs"][p, :nwc]
            fnw2 = np.maximum(fx**2 + fy**2 - fsw**2, 0.0)
            e += 0.5 * np.sum(np.where((fx != 0) | (fy != 0), fnw2 / knw + fsw**2 / ksw, 0.0))
        ib = s.bond_state == BOND_INTACT
        if np.any(ib):
            rb = s.bond_rbar[ib]
            area, inert = 2.0 * rb, (2.0 / 3.0) * rb**3
            fn = self._bond_hist["fn"][p][ib]
            fsb = self._bond_hist["fs"][p][ib]
            mb = self._bond_hist["m"][p][ib]
            knb, ksb = s.bond_kn[ib], s.bond_ks[ib]
            e += 0.5 * np.sum(fn**2 / (knb * area) + fsb**2 / (ksb * area) + mb**2 / (knb * inert))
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
        """Critical step min over bodies of √(m / k_tran) and √(I / k_rot) [s].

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

    def contacts(self) -> dict[str, np.ndarray]:
        """Active contacts (touching or bonded), one row per disc pair and per disc-wall contact.

        Columns: i, j (disc pairs: i < j; walls: j = −1 − wall), fx, fy (total force, linear +
        bond, on body i [N]: on the disc i from disc j, or from the wall; for a compressed pair
        it points from j to i), cx, cy (contact point [m]), bonded (bool). The force on j is
        the negative (Newton's third law).
        """
        s = self.state
        n = s.n_discs
        npairs = int(self._iv[L.IV_NPAIRS])
        pi, pj = self._pairs["pi"][:npairs], self._pairs["pj"][:npairs]
        pf = np.stack([self._pairs["fx"][:npairs], self._pairs["fy"][:npairs]], axis=1)
        ib = np.flatnonzero(s.bond_state == BOND_INTACT)
        bf = np.stack([self._bond_out["fx"][ib], self._bond_out["fy"][ib]], axis=1)
        _, _, touch, _ = self._touching_pairs()
        keys_p = pi[touch] * n + pj[touch]
        keys_b = s.bond_i[ib] * n + s.bond_j[ib]
        keys, inv = np.unique(np.concatenate([keys_p, keys_b]), return_inverse=True)
        f = np.zeros((keys.shape[0], 2))
        np.add.at(f, inv, np.concatenate([pf[touch], bf]))
        bonded = np.zeros(keys.shape[0], dtype=bool)
        bonded[inv[keys_p.shape[0] :]] = True
        i, j = keys // n, keys % n
        dx, dy = s.x[j] - s.x[i], s.y[j] - s.y[i]
        d = np.hypot(dx, dy)
        a = (s.radius[i] + 0.5 * (d - s.radius[i] - s.radius[j])) / d
        cx, cy = s.x[i] + a * dx, s.y[i] + a * dy
        nwc = int(self._iv[L.IV_NWC])
        wfx, wfy = self._wc["fx"][:nwc], self._wc["fy"][:nwc]
        wt = (wfx != 0) | (wfy != 0)
        wd, ww = self._wc["d"][:nwc][wt], self._wc["w"][:nwc][wt]
        fwx, fwy = wfx[wt], wfy[wt]
        fm = np.hypot(fwx, fwy)
        # contact point on the disc surface toward the wall (approx. along −force direction)
        ux, uy = -fwx / np.where(fm > 0, fm, 1), -fwy / np.where(fm > 0, fm, 1)
        wcx, wcy = s.x[wd] + s.radius[wd] * ux, s.y[wd] + s.radius[wd] * uy
        return {
            "i": np.concatenate([i, wd]).astype(np.int64),
            "j": np.concatenate([j, -1 - ww]).astype(np.int64),
            "fx": np.concatenate([-f[:, 0], fwx]),  # kernels store pair forces on j
            "fy": np.concatenate([-f[:, 1], fwy]),
            "cx": np.concatenate([cx, wcx]),
            "cy": np.concatenate([cy, wcy]),
            "bonded": np.concatenate([bonded, np.zeros(wd.shape[0], dtype=bool)]),
        }

    def crack_counts(self) -> tuple[int, int]:
        """Cumulative (tensile, shear) bond breaks."""
        st = self.state.bond_state
        return int(np.sum(st == 1)), int(np.sum(st == 2))

    # ------------------------------------------------------------------ cracks / taps
    def _collect(self, final: bool = False) -> None:
        """Move completed cracks (window passed) and their tap rows from the kernel buffers."""
        iv = self._iv
        t = self._taps
        nc, nt = int(iv[L.IV_NCRACK]), int(iv[L.IV_NTAP])
        if nc == 0:
            return
        wmax = int(iv[L.IV_WMAX]) if iv[L.IV_TAPS_ON] else -1
        cstep = t["c_step"][:nc]
        done = nc if final else int(np.searchsorted(cstep + wmax, self.step, side="right"))
        if done == 0:
            return
        gid0 = int(iv[L.IV_CRACKS_TOTAL]) - nc  # global id of buffer row 0
        tc = t["t_crack"][:nt]
        sel = tc < gid0 + done
        idx = np.flatnonzero(sel)
        order = idx[
            np.lexsort((t["t_offset"][idx], t["t_other"][idx], t["t_source"][idx], tc[idx]))
        ]
        taps = {
            "crack": t["t_crack"][order].astype(np.int64),
            "source": t["t_source"][order].astype(np.int64),
            "other": t["t_other"][order].astype(np.int64),
            "offset": t["t_offset"][order].astype(np.int32),
            "fx": t["t_fx"][order].copy(),
            "fy": t["t_fy"][order].copy(),
            "cx": t["t_cx"][order].copy(),
            "cy": t["t_cy"][order].copy(),
            "ref_fx": t["t_rfx"][order].copy(),
            "ref_fy": t["t_rfy"][order].copy(),
        }
        counts = np.bincount(taps["crack"] - gid0, minlength=done)[:done].astype(np.int64)
        starts = self._tap_rows_out + np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self._tap_rows_out += int(counts.sum())
        s = self.state
        bond = t["c_bond"][:done].copy()
        di, dj = t["c_i"][:done].copy(), t["c_j"][:done].copy()
        vs = self._shear_wave_speeds()
        cracks = {
            "step": t["c_step"][:done].copy(),
            "time": t["c_step"][:done] * self.dt,
            "x": t["c_x"][:done].copy(),
            "y": t["c_y"][:done].copy(),
            "bond": bond,
            "disc_i": di,
            "disc_j": dj,
            "mode": t["c_mode"][:done].astype(np.int8),
            "bond_class": s.bond_class[bond].astype(np.int8),
            "fn": t["c_fn"][:done].copy(),
            "fs": t["c_fs"][:done].copy(),
            "moment": t["c_m"][:done].copy(),
            "radius_i": self._equiv_radius(di),
            "radius_j": self._equiv_radius(dj),
            "shear_wave_speed": np.minimum(vs[di], vs[dj]),
            "tap_start": starts,
            "tap_count": counts,
        }
        self._pending_cracks.append(cracks)
        self._pending_taps.append(taps)
        # compact the kernel buffers
        keep = np.flatnonzero(~sel)
        for k in [k for k in t if k.startswith("t_")]:
            t[k][: keep.shape[0]] = t[k][keep]
        for k in [k for k in t if k.startswith("c_")]:
            t[k][: nc - done] = t[k][done:nc].copy()
        iv[L.IV_NTAP] = keep.shape[0]
        iv[L.IV_NCRACK] = nc - done

    def _shear_wave_speeds(self) -> F64:
        s = self.state
        out = np.empty(s.n_discs)
        for mat, cls in ((Material.SAND, 0), (Material.CALCITE, 2)):
            row = self.table[cls]
            sel = s.material == mat
            if np.any(sel):
                nu = poisson_from_kratio(row.kratio)
                out[sel] = [shear_wave_speed(row.emod, nu, float(r)) for r in s.density[sel]]
        return out

    def _equiv_radius(self, d: I64) -> F64:
        s = self.state
        r = s.radius[d].copy()
        c = s.clump[d]
        m = c >= 0
        if np.any(m):
            r[m] = np.sqrt(s.clump_mass[c[m]] / (s.density[d[m]] * math.pi))
        return r

    def _take(self, which: str, final: bool) -> dict[str, np.ndarray]:
        self._collect(final=final)
        pend = self._pending_cracks if which == "cracks" else self._pending_taps
        cols = CRACK_COLUMNS if which == "cracks" else TAP_COLUMNS
        dts = _CRACK_DTYPES if which == "cracks" else _TAP_DTYPES
        if not pend:
            return {c: np.zeros(0, dtype=dts.get(c, np.float64)) for c in cols}
        out = {c: np.concatenate([p[c] for p in pend]).astype(dts.get(c, np.float64)) for c in cols}
        pend.clear()
        return out

    def drain_cracks(self, *, final: bool = False) -> dict[str, np.ndarray]:
        """Cracks whose tap window (W_max steps) has passed, columns :data:`CRACK_COLUMNS`.

        Each crack is handed out once, in break order; ``tap_start``/``tap_count`` index the rows
        of :meth:`drain_taps` counted over the whole run. ``final=True`` also hands out the
        cracks whose window is still open (their tap rows stop at the current step).
        """
        return self._take("cracks", final)

    def drain_taps(self, *, final: bool = False) -> dict[str, np.ndarray]:
        """AE tap rows of the drained cracks (contiguous per crack), :data:`TAP_COLUMNS`."""
        return self._take("taps", final)

    # ------------------------------------------------------------------ checkpoint
    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue bit for bit (copies); see :meth:`from_state`."""
        self._sync_bonds()
        self._collect()
        if self._pending_cracks:
            raise RunError(
                "get_state: drain_cracks()/drain_taps() first (undrained rows would be lost)"
            )
        out = {f"state.{k}": v for k, v in self.state.to_dict().items()}
        for pre, dct in (
            ("disc", self._disc_f), ("pairs", self._pairs), ("wc", self._wc),
            ("wall", self._wall_ref), ("bh", self._bond_hist), ("bo", self._bond_out),
            ("taps", self._taps),
        ):  # fmt: skip
            for k, v in dct.items():
                out[f"{pre}.{k}"] = v.copy()
        out["engine.iv"] = self._iv.copy()
        out["engine.fp"] = self._fp.copy()
        out["engine.out"] = np.array([self._tap_rows_out], dtype=np.int64)
        return out

    def _restore(self, d: dict[str, np.ndarray]) -> None:
        state_keys = {k[6:]: v for k, v in d.items() if k.startswith("state.")}
        new = DemState.from_dict(state_keys)
        for k, v in vars(new).items():
            setattr(self.state, k, v)
        groups: dict[str, dict[str, np.ndarray]] = {
            "disc": {}, "pairs": {}, "wc": {}, "wall": {}, "bh": {}, "bo": {}, "taps": {},
        }  # fmt: skip
        for k, v in d.items():
            pre, _, name = k.partition(".")
            if pre in groups:
                groups[pre][name] = np.array(v, copy=True)
        self._disc_f, self._pairs, self._wc = groups["disc"], groups["pairs"], groups["wc"]
        self._wall_ref, self._bond_hist, self._bond_out = groups["wall"], groups["bh"], groups["bo"]
        self._taps = groups["taps"]
        self._iv = np.array(d["engine.iv"], dtype=np.int64)
        self._fp = np.array(d["engine.fp"], dtype=np.float64)
        self._tap_rows_out = int(d["engine.out"][0])
        self._bond_adj()

    @classmethod
    def from_state(
        cls, d: dict[str, np.ndarray], table: MaterialTable, *, threads: int = 0
    ) -> Simulation:
        """Rebuild a simulation from :meth:`get_state` output; continues bit for bit."""
        fp = d["engine.fp"]
        iv = d["engine.iv"]
        return cls(
            DemState(),
            table,
            damping=float(fp[L.FP_ALPHA]),
            threads=threads,
            window_max=int(iv[L.IV_WMAX]),
            skin=float(fp[L.FP_SKIN]),
            _restore=d,
        )


THICKNESS_M = 1.0


class _ThreadScope:
    """Set numba's thread count for the duration of a kernel call (0 = leave as is)."""

    def __init__(self, threads: int) -> None:
        self.threads = threads
        self.old = 0

    def __enter__(self) -> None:
        if self.threads > 0:
            self.old = numba.get_num_threads()
            numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))

    def __exit__(self, *exc: object) -> None:
        if self.threads > 0:
            numba.set_num_threads(self.old)
