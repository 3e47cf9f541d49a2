"""Small models shared by the engine tests (seeded, deterministic)."""

from __future__ import annotations

import math

import numpy as np

from mcsflow.engine import DemState, Simulation
from mcsflow.materials import MaterialTable

R = 1.0e-3


def lattice(nx: int, ny: int, pitch: float, rng: np.random.Generator | None = None):
    """Triangular lattice positions (x, y) [m] and radii R·U[0.9, 1.0] (or R without rng)."""
    k = np.arange(nx * ny)
    row, col = k // nx, k % nx
    x = (col + 0.5 * (row % 2)) * pitch
    y = row * pitch * math.sqrt(3.0) / 2.0
    r = np.full(k.shape[0], R) if rng is None else R * rng.uniform(0.9, 1.0, k.shape[0])
    return x, y, r


def bonded_specimen(
    table: MaterialTable,
    *,
    nx: int = 16,
    ny: int = 20,
    ten: float = 2.0e6,
    coh: float = 3.0e6,
    speed: float = 0.5,
    seed: int = 7,
    threads: int = 0,
    window_max: int = 20,
    material_calcite_share: float = 0.3,
) -> Simulation:
    """A bonded lattice between two platens closing at ``speed`` [m/s] each: breaks quickly."""
    rng = np.random.default_rng(seed)
    x, y, r = lattice(nx, ny, 2.0 * R, rng)
    mat = (rng.random(x.shape[0]) < material_calcite_share).astype(np.int64)
    st = DemState.from_arrays(x, y, r, density=2650.0, material=mat)
    top = float(np.max(y + r))
    bot = float(np.min(y - r))
    st.add_wall(-5 * R, top, (nx + 5) * 2 * R, top, 0.0, -speed)
    st.add_wall(-5 * R, bot, (nx + 5) * 2 * R, bot, 0.0, speed)
    sim = Simulation(st, table, damping=0.0157, threads=threads, window_max=window_max)
    i, j = sim.candidate_pairs(gap=0.25 * R)
    k = i.shape[0]
    sim.install_bonds(
        i,
        j,
        rng.uniform(0.5, 1.0, k),
        rng.normal(ten, 0.2 * ten, k),
        rng.normal(coh, 0.2 * coh, k),
        phi=10.0,
    )
    sim.dt = 0.8 * sim.critical_timestep()
    return sim


def pair_frame(sim: Simulation, row: int) -> tuple[float, float]:
    """(F_n, F_s) of contact ``row`` of ``sim.contacts()`` in the pair's own frame: F_n the
    compressive normal force on i [N] (along j → i), F_s its component along t = (−n_y, n_x)
    [N], with n the unit vector from i to j."""
    s = sim.state
    c = sim.contacts()
    i, j = int(c["i"][row]), int(c["j"][row])
    dx, dy = s.x[j] - s.x[i], s.y[j] - s.y[i]
    d = math.hypot(dx, dy)
    nx, ny = dx / d, dy / d
    fx, fy = float(c["fx"][row]), float(c["fy"][row])
    return -(fx * nx + fy * ny), -fx * ny + fy * nx
