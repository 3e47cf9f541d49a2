"""The 2-D bonded DEM engine (issue 3): discs, rigid clumps, walls, linear parallel bonds.

Public API (see ``docs/engine.md``):

- :class:`DemState` — structure-of-arrays state; ``DemState.from_arrays(x, y, r, density,
  material, clump)``; ``add_wall``; :func:`spatial_order` for cache-friendly disc order.
- :class:`Simulation` — owns the state, the neighbour list with contact history, bonds, AE taps;
  ``run(nsteps)`` advances whole blocks in one compiled call.
- :func:`pairs_within` — disc pairs closer than a gap (cell list, O(N)), for specimen building.

Threading: numba's ``workqueue`` layer is chosen unless ``NUMBA_THREADING_LAYER`` is set. On a
shared 2-core machine the OpenMP layer's sleeping workers made every parallel region wait for a
scheduler slice (2 threads 4-6x slower than 1 under load, measured); workqueue degrades
gracefully. It must be chosen before the thread pool starts (first import of the kernels).
"""

import os

import numba

if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "workqueue"

from mcsflow.engine.simulation import (
    BODY_TAP_COLUMNS,
    CRACK_COLUMNS,
    TAP_COLUMNS,
    Simulation,
    pairs_within,
)
from mcsflow.engine.state import (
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
