"""The engine's model state and buffers: the arrays the kernels work on, and how they grow.

:class:`ModelBuffers` is the base of :class:`~mcsflow.engine.Simulation`: it owns the
:class:`~mcsflow.engine.DemState`, the per-disc force buffers, the neighbour lists with their
contact history (disc pairs and disc-wall pairs), the bond history and outputs, the int64 counter
vector ``_iv`` and the float64 parameter vector ``_fp`` (indices in ``kernels.layout``). It packs
them into the kernels' namedtuple bundles, rebuilds the neighbour lists (growing the arrays when a
kernel asks for more room) and sets numba's thread count around each compiled call. The crack and
AE-tap buffers are allocated by :class:`~mcsflow.engine.events.EventOutput`.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.step import do_rebuild
from mcsflow.engine.kernels.tap_geometry import relink_taps
from mcsflow.engine.state import DemState
from mcsflow.errors import RunError
from mcsflow.materials import MaterialTable

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

# int32 pair indices (fewer bytes per pair-step; checkpoints with int64 ones are cast on restore)
_PAIR_FIELDS = {"pi": np.int32, "pj": np.int32, "fx": np.float64, "fy": np.float64,
                "ti": np.float64, "tj": np.float64, "in_idx": np.int32,
                "live": np.uint8}  # fmt: skip
PAIR_INDEX_FIELDS = ("pi", "pj", "in_idx")
WALL_SERVO_FIELDS = ("sv_target", "sv_gain", "sv_vmax", "sv_len", "sv_nx", "sv_ny")
"""Per-wall servo parameters (``kernels.quasistatic``); a gain of 0 leaves the wall alone."""
_WC_FIELDS = {"d": np.int64, "w": np.int64, "fx": np.float64, "fy": np.float64,
              "tq": np.float64}  # fmt: skip


def grow_array(a: np.ndarray, cap: int) -> np.ndarray:
    """Copy of ``a`` with its last axis grown to ``cap`` (zeros appended)."""
    shape = (*a.shape[:-1], cap)
    out = np.zeros(shape, dtype=a.dtype)
    out[..., : a.shape[-1]] = a
    return out


class ModelBuffers:
    """Arrays of a running model and their bookkeeping (base of the Simulation mixins)."""

    state: DemState
    table: MaterialTable
    threads: int
    _classes: Any
    _iv: I64
    _fp: F64
    _disc_f: dict[str, np.ndarray]
    _pairs: dict[str, np.ndarray]
    _wc: dict[str, np.ndarray]
    _wall_ref: dict[str, np.ndarray]
    _bond_h: F64
    _bond_hist: dict[str, np.ndarray]
    _bond_hist_k: dict[str, np.ndarray]
    _bond_out: dict[str, np.ndarray]
    _taps: dict[str, np.ndarray]
    _badj_ptr: I64
    _badj: npt.NDArray[np.int32]
    _bond_ij: tuple[npt.NDArray[np.int32], npt.NDArray[np.int32]]

    @property
    def step(self) -> int:
        """Steps completed."""
        return int(self._iv[L.IV_STEP])

    @property
    def dt(self) -> float:
        """Time step Δt [s]."""
        return float(self._fp[L.FP_DT])

    def _alloc(self, n: int) -> None:
        """Zeroed force, contact and bond buffers: ``n`` discs, the state's walls and bonds."""
        s = self.state
        cap_p = max(16, 4 * n)
        self._disc_f = {k: np.zeros(n) for k in ("fx", "fy", "tq")}
        self._disc_f["xref"] = np.full(n, np.inf)
        self._disc_f["yref"] = np.full(n, np.inf)
        self._disc_f["dr"] = np.zeros(n)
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
            **{k: np.zeros(s.n_walls) for k in WALL_SERVO_FIELDS},
        }
        self._set_bond_history(np.stack([s.bond_fn, s.bond_fs, s.bond_m], axis=1))
        self._bond_out = {k: np.zeros(s.n_bonds) for k in ("fx", "fy", "ti", "tj")}
        self._bond_out["brk"] = np.zeros(s.n_bonds, dtype=np.int64)
        self._bond_adj()

    def _set_bond_history(self, h: F64) -> None:
        """Bond history record ``h`` (nb, 3): F̄_n, F̄_s [N], M̄ [N m] of every bond now.

        The force pass updates it in place (one read and one write per value; a step stopped
        after its force pass resumes after it, see ``kernels.step``). ``_bond_hist`` holds the
        (2, nb) views ``fn, fs, m`` of it that the crack and tap kernels and the checkpoint read
        as the double-buffered rows ``[parity, b]``: both rows are the same memory (stride 0).

        ``_bond_hist_k`` is what the kernels get: the same views, or without bonds (2, 1) views
        of a zero row, which they never index (their loops run over ``B.i``). numpy calls an
        empty view contiguous, so a bondless model (genesis) would otherwise hand numba a
        C-layout array and cost a second compiled copy of the step loop and of every kernel
        that takes the bonds.
        """
        self._bond_h = np.ascontiguousarray(h, dtype=np.float64).reshape(-1, 3)
        self._bond_hist = _row_views(self._bond_h)
        nb = self._bond_h.shape[0]
        self._bond_hist_k = self._bond_hist if nb else _row_views(np.zeros((1, 3)))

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
        # int32 copies for the kernels (bytes per bond-step); the state keeps its int64 arrays
        self._badj = np.ascontiguousarray(enc[order]).astype(np.int32)
        self._bond_ij = (s.bond_i.astype(np.int32), s.bond_j.astype(np.int32))

    def _bundles(self) -> tuple[Any, ...]:
        s = self.state
        f = self._disc_f
        D = L.Discs(
            s.x, s.y, s.theta, s.vx, s.vy, s.omega, s.radius, s.mass, s.inertia, s.material,
            s.clump, f["fx"], f["fy"], f["tq"], f["xref"], f["yref"], f["dr"],
        )  # fmt: skip
        C = L.Clumps(
            s.clump_x, s.clump_y, s.clump_theta, s.clump_vx, s.clump_vy, s.clump_omega,
            s.clump_mass, s.clump_inertia, s.clump_ptr, s.clump_members, s.clump_dx, s.clump_dy,
        )  # fmt: skip
        W = L.Walls(
            s.wall_x0, s.wall_y0, s.wall_x1, s.wall_y1, s.wall_vx, s.wall_vy, s.wall_active,
            *(self._wall_ref[k] for k in ("xref", "yref", *WALL_SERVO_FIELDS)),
        )  # fmt: skip
        p = self._pairs
        P = L.Pairs(
            p["ptr"], p["pi"], p["pj"], p["fs"], p["fx"], p["fy"], p["ti"], p["tj"],
            p["in_ptr"], p["in_idx"], p["live"],
        )  # fmt: skip
        w = self._wc
        WC = L.WallC(w["ptr"], w["d"], w["w"], w["fs"], w["fx"], w["fy"], w["tq"])
        h = self._bond_hist_k
        o = self._bond_out
        B = L.Bonds(
            *self._bond_ij, s.bond_class, s.bond_rbar, s.bond_kn, s.bond_ks, s.bond_ten,
            s.bond_coh, *self._failure_sets(), self._bond_h, h["fn"], h["fs"], h["m"], s.bond_state,
            o["fx"], o["fy"], o["ti"], o["tj"], o["brk"], self._badj_ptr, self._badj,
        )  # fmt: skip
        T = L.Taps(*(self._taps[k] for k in L.Taps._fields))
        return D, C, W, P, WC, B, T

    def _failure_sets(self) -> tuple[np.ndarray, F64, F64]:
        """(code (nb,), tan φ̄ (k,), β̄ (k,)): the distinct (tan φ̄, β̄) pairs of the bonds as a
        table and each bond's row in it (uint8 up to 256 rows, else int32).

        One byte per bond-step instead of two float64 values; the table holds exactly the
        values ``tan(radians(bond_phi))`` and ``bond_beta`` of its bonds. Rebuilt when
        ``bond_phi`` or ``bond_beta`` changed since the last call (compared by value, so an
        in-place edit of the state's arrays is seen).
        """
        s = self.state
        c = getattr(self, "_fset_cache", None)
        if (
            c is not None
            and c[0].shape == s.bond_phi.shape
            and np.array_equal(c[0], s.bond_phi)
            and np.array_equal(c[1], s.bond_beta)
        ):
            return c[2], c[3], c[4]
        tp = np.tan(np.radians(s.bond_phi))
        if s.n_bonds:
            rows, code = np.unique(np.stack([tp, s.bond_beta], axis=1), axis=0, return_inverse=True)
        else:
            rows, code = np.zeros((1, 2)), np.zeros(0, dtype=np.int64)
        code_t = np.uint8 if rows.shape[0] <= 256 else np.int32
        out = (code.ravel().astype(code_t), rows[:, 0].copy(), rows[:, 1].copy())
        self._fset_cache = (s.bond_phi.copy(), s.bond_beta.copy(), *out)
        return out

    def _bundles_forces(self) -> tuple[Any, ...]:
        D, _C, W, P, WC, B, _T = self._bundles()
        return D, W, P, WC, B, self._classes, self._iv, self._fp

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
        if cap > np.iinfo(np.int32).max:
            raise RunError(f"engine: {need} neighbour pairs exceed the int32 pair index")
        for k in (*_PAIR_FIELDS, "fs"):
            self._pairs[k] = grow_array(self._pairs[k], cap)

    def _grow_wc(self, need: int) -> None:
        cap = int(need * 1.5) + 16
        for k in (*_WC_FIELDS, "fs"):
            self._wc[k] = grow_array(self._wc[k], cap)

    def _status(self, st: int) -> None:
        if st == L.ST_RUNAWAY:
            d = int(self._iv[L.IV_BAD_DISC])
            raise RunError(
                f"engine: disc {d} ran away (NaN or speed > {self._fp[L.FP_VMAX]:g} m/s) "
                f"at step {int(self._iv[L.IV_BAD_STEP])}; reduce the time step or check the model"
            )

    def _sync_bonds(self) -> None:
        s = self.state
        s.bond_fn[:] = self._bond_h[:, 0]
        s.bond_fs[:] = self._bond_h[:, 1]
        s.bond_m[:] = self._bond_h[:, 2]

    def _threads(self) -> ThreadScope:
        return ThreadScope(self.threads)


class ThreadScope:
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


def _row_views(rec: F64) -> dict[str, np.ndarray]:
    """(2, nb) stride-0 views ``fn, fs, m`` of the columns of a record ``rec`` (nb, 3)."""
    st = rec.strides
    return {
        k: np.lib.stride_tricks.as_strided(rec[:, c], (2, rec.shape[0]), (0, st[0]))
        for c, k in enumerate(("fn", "fs", "m"))
    }
