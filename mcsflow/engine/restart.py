"""State save and restore of a running model: everything needed to continue bit for bit.

:class:`Restart` is a mixin of :class:`~mcsflow.engine.Simulation`; ``get_state`` returns flat
named arrays (written by :mod:`mcsflow.io.checkpoint`), ``from_state`` rebuilds a simulation from
them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mcsflow.engine.buffers import PAIR_INDEX_FIELDS, WALL_SERVO_FIELDS
from mcsflow.engine.events import EventOutput
from mcsflow.engine.kernels import layout as L
from mcsflow.engine.state import BOND_INTACT, DemState
from mcsflow.errors import RunError
from mcsflow.materials import MaterialTable


class Restart(EventOutput):
    """Checkpoint and restore (mixin of :class:`~mcsflow.engine.Simulation`)."""

    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue bit for bit (copies); see :meth:`from_state`."""
        self._sync_bonds()
        self._collect()
        self._uncollect_body()  # undrained body-tap rows stay in the saved buffer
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
        self._pad_taps()
        # checkpoints written before the quasi-static controls: pad with their defaults
        n, nw = self.state.n_discs, self.state.n_walls
        self._disc_f.setdefault("dr", np.zeros(n))
        # written before the pair liveness flags: every pair may hold values (the next force
        # pass writes them all)
        self._pairs.setdefault("live", np.ones(self._pairs["pi"].shape[0], dtype=np.uint8))
        for k in PAIR_INDEX_FIELDS:  # int64 in checkpoints written before int32 pair indices
            self._pairs[k] = self._pairs[k].astype(np.int32)
        for k in WALL_SERVO_FIELDS:
            self._wall_ref.setdefault(k, np.zeros(nw))
        self._iv = np.zeros(L.IV_SIZE, dtype=np.int64)
        self._fp = np.zeros(L.FP_SIZE, dtype=np.float64)
        iv, fp = np.asarray(d["engine.iv"]), np.asarray(d["engine.fp"])
        self._iv[: iv.shape[0]] = iv
        self._fp[: fp.shape[0]] = fp
        self._tap_rows_out = int(d["engine.out"][0])
        # the bond history: row `parity` of the saved (2, nb) arrays holds the current values
        # (a broken bond's are 0; checkpoints of the two-row history may hold the values of
        # the step before its break, never read)
        p = int(self._iv[L.IV_PARITY])
        h = np.stack([self._bond_hist[k][p] for k in ("fn", "fs", "m")], 1)
        h[self.state.bond_state != BOND_INTACT] = 0.0
        self._set_bond_history(h)
        self._bond_adj()

    @classmethod
    def from_state(cls, d: dict[str, np.ndarray], table: MaterialTable, *, threads: int = 0) -> Any:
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
