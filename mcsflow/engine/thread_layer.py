"""Which numba threading layer the engine's parallel kernels run on (chosen once per process).

Measured on the 2-core machine (`docs/engine.md`, "Threading"; alternating pairs on a noisy
shared host): OpenMP with passive waiting runs the 40k engine benchmark 1.29x faster than
numba's ``workqueue`` layer (median of 10 pairs) and the scale-0.1 run in about half the time;
on the 200k scale-1 specimen the gain (5-20 %) is within the host's noise. Beside one or two
other busy processes, and with one thread, it is as fast as ``workqueue``. OpenMP's default
*active* waiting is what made it slow under load (its spinning workers take the cores that the
preempted thread needs), so the engine asks for ``OMP_WAIT_POLICY=passive``.

The policy is read once, when libgomp is loaded (``kernels/__init__`` starts numba's pool).
If libgomp is already in the process (loaded by another library) and nobody set the policy, it
can no longer be set: the engine then takes ``workqueue``. ``NUMBA_THREADING_LAYER`` (or
``NUMBA_THREADING_LAYER_PRIORITY``) in the environment overrides all of this.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

import numba

LAYER_ENV = "NUMBA_THREADING_LAYER"
PRIORITY_ENV = "NUMBA_THREADING_LAYER_PRIORITY"
WAIT_ENV = "OMP_WAIT_POLICY"
#: the engine's order of preference: OpenMP (passive), then workqueue; TBB last
PRIORITY = ["omp", "workqueue", "tbb"]


def gomp_loaded(maps: Path = Path("/proc/self/maps")) -> bool:
    """Whether GNU OpenMP (libgomp) is already mapped into this process (Linux; else False)."""
    try:
        return "libgomp" in maps.read_text(encoding="ascii", errors="replace")
    except OSError:
        return False


def choose(environ: MutableMapping[str, str], *, gomp_already_loaded: bool) -> str:
    """Decide the layer request and set the wait policy in ``environ`` (unless set).

    Returns the value for ``numba.config.THREADING_LAYER``: ``"user"`` when the environment
    already names a layer (nothing is changed), ``"workqueue"`` when libgomp was loaded
    without a wait policy, else ``"default"`` with :data:`PRIORITY` (OpenMP if it loads,
    otherwise workqueue), after ``OMP_WAIT_POLICY=passive`` is put in ``environ``.
    """
    if LAYER_ENV in environ or PRIORITY_ENV in environ:
        return "user"
    if gomp_already_loaded and WAIT_ENV not in environ:
        return "workqueue"
    environ.setdefault(WAIT_ENV, "passive")
    return "default"


def configure() -> str:
    """Apply :func:`choose` to this process (before numba starts its threads); returns it."""
    how = choose(os.environ, gomp_already_loaded=gomp_loaded())
    if how == "workqueue":
        numba.config.THREADING_LAYER = "workqueue"
    elif how == "default":
        numba.config.THREADING_LAYER_PRIORITY = list(PRIORITY)
        numba.config.THREADING_LAYER = "default"
    return how


__all__ = ["PRIORITY", "choose", "configure", "gomp_loaded"]
