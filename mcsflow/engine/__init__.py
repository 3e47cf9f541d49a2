"""The 2-D bonded DEM engine (issue 3): discs, rigid clumps, walls, linear parallel bonds.

Public API (see ``docs/engine.md``):

- :class:`DemState` — structure-of-arrays state; ``DemState.from_arrays(x, y, r, density,
  material, clump)``; ``add_wall``; :func:`spatial_order` for cache-friendly disc order.
- :class:`Simulation` — owns the state, the neighbour list with contact history, bonds, AE taps;
  ``run(nsteps)`` advances whole blocks in one compiled call.
- :func:`pairs_within` — disc pairs closer than a gap (cell list, O(N)), for specimen building.

Threading: OpenMP with passive waiting when it loads, else numba's ``workqueue`` layer, unless
``NUMBA_THREADING_LAYER`` is set (:mod:`mcsflow.engine.thread_layer`, measured there). It must be
chosen before the thread pool starts (``kernels/__init__`` starts it).
"""

from mcsflow.engine.thread_layer import configure as _configure_threads

_configure_threads()  # before kernels/__init__ starts numba's threads (and loads libgomp)

from mcsflow.engine.simulation import (  # noqa: E402
    BODY_TAP_COLUMNS,
    CRACK_COLUMNS,
    TAP_COLUMNS,
    Simulation,
    pairs_within,
)
from mcsflow.engine.state import (  # noqa: E402
    BOND_INTACT,
    BOND_NEVER,
    BOND_SHEAR,
    BOND_TENSION,
    DemState,
    disc_mass_inertia,
    spatial_order,
)

__all__ = [
    "BODY_TAP_COLUMNS",
    "BOND_INTACT",
    "BOND_NEVER",
    "BOND_SHEAR",
    "BOND_TENSION",
    "CRACK_COLUMNS",
    "TAP_COLUMNS",
    "DemState",
    "Simulation",
    "disc_mass_inertia",
    "pairs_within",
    "spatial_order",
]
