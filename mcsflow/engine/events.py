"""Event output of a running model: the crack and AE-tap buffers the kernels fill, and how their
rows are collected and handed out (``drain_cracks``, ``drain_taps``, ``drain_body_taps``).

:class:`EventOutput` is a mixin of :class:`~mcsflow.engine.Simulation`. A crack is handed out once
its tap window (W_max steps) has passed; its break-step tap rows are contiguous and counted over
the whole run; body-tap rows are handed out as they are written, in step order
(docs/store-layout.md ``cracks``, ``ae_taps``, ``ae_body_taps``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from mcsflow.engine.bodies import THICKNESS_M
from mcsflow.engine.buffers import ModelBuffers, grow_array
from mcsflow.engine.kernels import layout as L
from mcsflow.engine.kernels.body_taps import rows_in_order
from mcsflow.engine.kernels.tap_geometry import body_ids
from mcsflow.engine.kernels.taps import bond_strain_energy
from mcsflow.errors import RunError
from mcsflow.materials import Material, poisson_from_kratio

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

CRACK_COLUMNS: tuple[str, ...] = (
    "step", "time", "x", "y", "bond", "disc_i", "disc_j", "mode", "bond_class", "fn", "fs",
    "moment", "radius_i", "radius_j", "shear_wave_speed", "tap_start", "tap_count", "body_i",
    "body_j", "bond_energy",
)  # fmt: skip
"""Columns of :meth:`Simulation.drain_cracks` (docs/store-layout.md ``cracks``)."""

TAP_COLUMNS: tuple[str, ...] = (
    "crack", "source", "other", "offset", "fx", "fy", "cx", "cy", "ref_fx", "ref_fy", "body",
    "other_body",
)  # fmt: skip
"""Columns of :meth:`Simulation.drain_taps` (docs/store-layout.md ``ae_taps``)."""

BODY_TAP_COLUMNS: tuple[str, ...] = (
    "step", "body", "fx", "fy", "mxx", "mxy", "myx", "myy", "x", "y", "n_contacts",
)  # fmt: skip
"""Columns of :meth:`Simulation.drain_body_taps` (docs/store-layout.md ``ae_body_taps``)."""

_CRACK_DTYPES = {"step": np.int64, "bond": np.int64, "disc_i": np.int64, "disc_j": np.int64,
                 "mode": np.int8, "bond_class": np.int8, "tap_start": np.int64,
                 "tap_count": np.int64, "body_i": np.int64, "body_j": np.int64}  # fmt: skip
_TAP_DTYPES = {"crack": np.int64, "source": np.int64, "other": np.int64, "offset": np.int32,
               "body": np.int64, "other_body": np.int64}  # fmt: skip
_BODY_TAP_DTYPES = {"step": np.int64, "body": np.int64, "n_contacts": np.int32}

_TAP_FIELDS = {
    "c_step": np.int64, "c_bond": np.int64, "c_i": np.int64, "c_j": np.int64,
    "c_mode": np.int64, "c_x": np.float64, "c_y": np.float64, "c_fn": np.float64,
    "c_fs": np.float64, "c_m": np.float64,
    "t_crack": np.int64, "t_source": np.int64, "t_other": np.int64, "t_offset": np.int64,
    "t_fx": np.float64, "t_fy": np.float64, "t_cx": np.float64, "t_cy": np.float64,
    "t_rfx": np.float64, "t_rfy": np.float64,
    "a_crack": np.int64, "a_source": np.int64, "a_other": np.int64, "a_step0": np.int64,
    "a_rfx": np.float64, "a_rfy": np.float64, "a_pair": np.int64, "a_bond": np.int64,
    "s_body": np.int64, "s_until": np.int64, "b_slot": np.int64,
    "u_step": np.int64, "u_body": np.int64, "u_fx": np.float64, "u_fy": np.float64,
    "u_mxx": np.float64, "u_mxy": np.float64, "u_myx": np.float64, "u_myy": np.float64,
    "u_x": np.float64, "u_y": np.float64, "u_nc": np.int64,
    "b_group": np.int64, "b_gnext": np.int64, "b_ring": np.int64, "b_rnext": np.int64,
    "b_last": np.int64,
    "g_head": np.int64, "g_rhead": np.int64, "g_n": np.int64, "g_end": np.int64,
    "g_tap": np.int64, "g_x0": np.float64, "g_y0": np.float64, "g_x1": np.float64,
    "g_y1": np.float64, "g_rad": np.float64,
    "k_dur": np.int64, "k_tap": np.int64, "k_rad": np.float64,
}  # fmt: skip
#: per-body / per-group tap-group arrays and their fill value (-1: none)
_GROUP_FILL = {"b_group": -1, "b_gnext": -1, "b_ring": -1, "b_rnext": -1, "b_last": 0,
               "g_head": -1, "g_rhead": -1}  # fmt: skip
_U_FIELDS = {"step": "u_step", "body": "u_body", "fx": "u_fx", "fy": "u_fy", "mxx": "u_mxx",
             "mxy": "u_mxy", "myx": "u_myx", "myy": "u_myy", "x": "u_x", "y": "u_y",
             "n_contacts": "u_nc"}  # fmt: skip


class EventOutput(ModelBuffers):
    """Crack and AE-tap rows of the model (mixin of :class:`~mcsflow.engine.Simulation`)."""

    _pending_cracks: list[dict[str, np.ndarray]]
    _pending_taps: list[dict[str, np.ndarray]]
    _pending_body: list[dict[str, np.ndarray]]
    _tap_rows_out: int
    _crack_rows_out: int

    def _alloc_taps(self, cap_c: int, cap_t: int) -> None:
        """Zeroed crack (``cap_c`` rows), break-entry and tap (``cap_t`` rows) buffers; one
        body-tap slot per body (discs + clumps); ``cap_t`` body-tap rows."""
        cap_a = max(4, cap_t // 16)
        nbody = self.state.n_discs + self.state.n_clumps
        caps = {"c": cap_c, "a": cap_a, "t": cap_t, "s": max(1, nbody), "b": max(1, nbody)}
        caps["u"] = cap_t
        caps["g"] = max(1, nbody) + 1
        caps["k"] = 0
        self._taps = {k: np.zeros(caps[k[0]], dtype=dt) for k, dt in _TAP_FIELDS.items()}
        self._taps["b_slot"][:] = -1
        for k, v in _GROUP_FILL.items():
            self._taps[k][:] = v

    def _pad_taps(self) -> None:
        """Add the tap-group arrays a checkpoint written before them lacks (it resumes with
        the fixed W_max rule, iv[IV_TAP_RULE] = 0, as it was written)."""
        nbody = self.state.n_discs + self.state.n_clumps
        caps = {"b": max(1, nbody), "g": max(1, nbody) + 1, "k": 0}
        for k, dt in _TAP_FIELDS.items():
            if k not in self._taps:
                self._taps[k] = np.full(caps[k[0]], _GROUP_FILL.get(k, 0), dtype=dt)

    def set_tap_rule(
        self,
        rule: str,
        *,
        durations: npt.NDArray[np.int64] | None = None,
        tap_steps: npt.NDArray[np.int64] | None = None,
        radii: npt.NDArray[np.float64] | None = None,
        cluster: str = "contact",
        cluster_radii: float = 3.0,
    ) -> None:
        """How long the source bodies of a crack are tapped (before any crack).

        ``"window_max"``: W_max steps after each of the body's cracks (every re-clustering of
        the cracks is covered up to W_max).  ``"event"``: as long as the crack's group needs
        them: cracks are grouped as the ``[ae]`` rule ``cluster`` clusters them (coarser: a
        crack joins every live group it could join, and they merge), and a group's bodies are
        tapped until max over its cracks of step + ``tap_steps[bond]``, at most W_max after the
        body's latest crack (docs/ae.md "How long a body is tapped").  Per bond (n_bonds,):
        ``durations`` the crack window d [steps] of the rule (a group stays open to new cracks
        until max(step + d)), ``tap_steps`` >= ``durations``, ``radii`` the larger source radius
        R_max [m] (``distance`` rule: a crack joins groups whose box of crack points lies within
        ``cluster_radii`` × R_max).
        """
        if self._iv[L.IV_CRACKS_TOTAL] > 0:
            raise RunError("set_tap_rule: cracks were already recorded with the old rule")
        if rule == "window_max":
            self._iv[L.IV_TAP_RULE] = L.TAP_WINDOW_MAX
            return
        if rule != "event":
            raise RunError(f"output.ae_taps: must be 'event' or 'window_max', got {rule!r}")
        if cluster not in L.TAP_CLUSTER_RULES:
            raise RunError(f"ae.cluster: unknown rule {cluster!r}")
        nb = self.state.n_bonds
        arrs = []
        for name, a, dt in (("durations", durations, np.int64), ("tap_steps", tap_steps, np.int64),
                            ("radii", radii, np.float64)):  # fmt: skip
            if a is None or np.shape(a) != (nb,):
                raise RunError(f"set_tap_rule: {name} must have one value per bond ({nb})")
            arrs.append(np.ascontiguousarray(a, dtype=dt))
        dur, tap, rad = arrs
        if nb and (dur.min() < 0 or np.any(tap < dur)):
            raise RunError("set_tap_rule: need 0 <= durations <= tap_steps")
        self._taps["k_dur"], self._taps["k_tap"], self._taps["k_rad"] = dur, tap, rad
        self._iv[L.IV_TAP_RULE] = L.TAP_EVENT
        self._iv[L.IV_TAP_CLUSTER] = L.TAP_CLUSTER_RULES.index(cluster)
        self._fp[L.FP_TAP_RADII] = float(cluster_radii)

    @property
    def tap_rule(self) -> str:
        """``"event"`` or ``"window_max"`` (see :meth:`set_tap_rule`)."""
        return "event" if self._iv[L.IV_TAP_RULE] == L.TAP_EVENT else "window_max"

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
        cap_u = t["u_step"].shape[0]
        nu, nslot = int(self._iv[L.IV_NBTAP]), int(self._iv[L.IV_NSLOT])
        need_u = max(int(self._iv[L.IV_NEED_U]), nu + nslot)
        new_u = cap_u
        room = min(64 * nslot, max(16 * nslot, 1 << 20))  # steps of rows between collections
        while new_u < 2 * need_u or new_u - nu < room:
            new_u *= 2
        for k in t:
            if k[0] in "sbgk":
                continue  # per body, group or bond: never grows
            cap = {"c": new_c, "a": new_a, "t": new_t, "u": new_u}[k[0]]
            if t[k].shape[0] != cap:
                t[k] = grow_array(t[k], cap)

    def set_window_max(self, steps: int) -> None:
        """Set W_max [steps] before any crack (the run layer sizes it from the AE rules)."""
        if steps < 0:
            raise RunError(f"output.ae_window_max: must be >= 0, got {steps}")
        if self._iv[L.IV_CRACKS_TOTAL] > 0:
            raise RunError("set_window_max: cracks were already recorded with the old W_max")
        self._iv[L.IV_WMAX] = int(steps)

    def _collect_body(self) -> None:
        """Move every body-tap row from the kernel buffer (step order; by body within a step)."""
        nu = int(self._iv[L.IV_NBTAP])
        if nu == 0:
            return
        t = self._taps
        step, body = t["u_step"][:nu], t["u_body"][:nu]
        # the kernel keeps its slots in body order, so the rows come in (step, body) order;
        # rows of an older saved state may not
        order = slice(0, nu) if rows_in_order(step, body) else np.lexsort((body, step))
        self._pending_body.append(
            {
                c: t[f][order].astype(_BODY_TAP_DTYPES.get(c, np.float64))
                for c, f in _U_FIELDS.items()
            }
        )
        self._iv[L.IV_NBTAP] = 0

    def _uncollect_body(self) -> None:
        """Put collected, undrained body-tap rows back at the front of the kernel buffer (so
        that a saved state holds them)."""
        if not self._pending_body:
            return
        rows = {c: np.concatenate([p[c] for p in self._pending_body]) for c in _U_FIELDS}
        self._pending_body.clear()
        t = self._taps
        nu = int(self._iv[L.IV_NBTAP])
        n = rows["step"].shape[0]
        cap = t["u_step"].shape[0]
        while cap < n + nu:
            cap *= 2
        for c, f in _U_FIELDS.items():
            if t[f].shape[0] != cap:
                t[f] = grow_array(t[f], cap)
            t[f][n : n + nu] = t[f][:nu].copy()
            t[f][:n] = rows[c]
        self._iv[L.IV_NBTAP] = n + nu

    def _collect(self, final: bool = False) -> None:
        """Move completed cracks (window passed) and their tap rows from the kernel buffers,
        and every body-tap row."""
        self._collect_body()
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
        taps["body"] = body_ids(taps["source"], self.state.clump)
        taps["other_body"] = body_ids(taps["other"], self.state.clump)
        counts = np.bincount(taps["crack"] - gid0, minlength=done)[:done].astype(np.int64)
        starts = self._tap_rows_out + np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self._tap_rows_out += int(counts.sum())
        s = self.state
        bond = t["c_bond"][:done].copy()
        di, dj = t["c_i"][:done].copy(), t["c_j"][:done].copy()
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
            "shear_wave_speed": np.minimum(
                self._shear_wave_speeds(di), self._shear_wave_speeds(dj)
            ),
            "tap_start": starts,
            "tap_count": counts,
            "body_i": body_ids(di, s.clump),
            "body_j": body_ids(dj, s.clump),
        }
        cracks["bond_energy"] = bond_strain_energy(
            cracks["fn"], cracks["fs"], cracks["moment"], s.bond_kn[bond], s.bond_ks[bond],
            s.bond_rbar[bond], THICKNESS_M,
        )  # fmt: skip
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

    def _shear_wave_speeds(self, d: I64) -> F64:
        """Eq 16 shear-wave speed [m/s] of discs ``d`` (their material's class and density)."""
        s = self.state
        out = np.empty(d.shape[0])
        for mat, cls in ((Material.SAND, 0), (Material.CALCITE, 2)):
            row = self.table[cls]
            sel = s.material[d] == mat
            if np.any(sel):
                nu = poisson_from_kratio(row.kratio)
                # shear_wave_speed, the same operations on every density at once
                out[sel] = np.sqrt(row.emod / (2.0 * (1.0 + nu) * s.density[d[sel]]))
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
        """AE tap rows of the drained cracks (contiguous per crack), :data:`TAP_COLUMNS`: the
        contacts of the source bodies at the break step (offset 0)."""
        return self._take("taps", final)

    def drain_body_taps(self, *, final: bool = False) -> dict[str, np.ndarray]:
        """Body-tap rows written so far and not yet handed out, :data:`BODY_TAP_COLUMNS`, in
        step order (by body within a step); ``final`` has no effect (every row written is
        complete)."""
        self._collect_body()
        pend = self._pending_body
        if not pend:
            return {c: np.zeros(0, dtype=_BODY_TAP_DTYPES.get(c, np.float64)) for c in _U_FIELDS}
        out = {c: np.concatenate([p[c] for p in pend]) for c in _U_FIELDS}
        pend.clear()
        return out
