"""Crack durations: the window during which a crack's event stays open (Hazzard & Young).

``shear_wave``: t_d = 2 R_max / (0.5 V_s), R_max the larger source radius [m], V_s the shear-wave
speed of the slower source material (eq 16, stored per crack) [m/s]; ``time``: a fixed t_d [s];
``steps``: a fixed number of steps.  Durations are converted to whole steps,
d = ceil(t_d / Δt) (with a relative tolerance of 1e-9 so that a t_d that is an exact multiple of
Δt is not rounded up by floating-point noise).  Offsets 0..d after the break belong to the window.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mcsflow.config.ae import AEConfig
from mcsflow.errors import InputFileError

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


def crack_durations(
    cfg: AEConfig,
    radius_i: FloatArray,
    radius_j: FloatArray,
    shear_wave_speed: FloatArray,
    timestep: float,
) -> IntArray:
    """Window length of each crack in steps, shape (n_crack,)."""
    n = np.asarray(radius_i).shape[0]
    if cfg.window == "steps":
        return np.full(n, cfg.window_steps, dtype=np.int64)
    if not (np.isfinite(timestep) and timestep > 0.0):
        raise InputFileError(f"ae_taps.timestep: must be a positive time step, got {timestep!r}")
    if cfg.window == "time":
        td = np.full(n, cfg.window_time)
    else:
        vs = np.asarray(shear_wave_speed, dtype=np.float64)
        if n and not (np.all(np.isfinite(vs)) and np.all(vs > 0.0)):
            raise InputFileError("cracks.shear_wave_speed: must be positive and finite")
        rmax = np.maximum(np.asarray(radius_i, np.float64), np.asarray(radius_j, np.float64))
        td = 2.0 * rmax / (0.5 * vs)
    return np.ceil(td / timestep * (1.0 - 1e-9)).astype(np.int64)


def check_window_max(cfg: AEConfig, durations: IntArray, window_max: int) -> None:
    """Refuse crack windows longer than the recorded W_max (the taps end there)."""
    if durations.size == 0:
        return
    worst = int(durations.max())
    if worst > window_max:
        k = int(np.argmax(durations))
        key = {"steps": "ae.window_steps", "time": "ae.window_time"}.get(cfg.window, "ae.window")
        raise InputFileError(
            f"{key}: crack {k} needs a window of {worst} steps but the store recorded only "
            f"window_max = {window_max} steps of taps; choose a shorter window "
            f"(ae.window = 'steps' with window_steps <= {window_max}) or re-run with a larger "
            "recorded window"
        )
