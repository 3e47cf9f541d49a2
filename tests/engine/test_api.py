"""API used by the specimen builder and the loading layer: pairs, radii, walls, diagnostics."""

from __future__ import annotations

import numpy as np

from mcsflow.config.engine import EngineConfig
from mcsflow.engine import DemState, Simulation, pairs_within, spatial_order
from mcsflow.materials import MaterialTable, damping_from_quality
from tests.engine.helpers import R


def test_pairs_within_matches_brute_force() -> None:
    """Cell-list pairs equal the O(N²) answer on a random cloud (gap and relative tolerance)."""
    rng = np.random.default_rng(3)
    n = 400
    x, y = rng.uniform(0, 40 * R, n), rng.uniform(0, 40 * R, n)
    r = rng.uniform(0.5, 1.5, n) * R
    i, j = pairs_within(x, y, r, gap=0.1 * R, rel=0.05)
    d = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    lim = (r[:, None] + r[None, :]) * 1.05 + 0.1 * R
    bi, bj = np.nonzero(np.triu(d < lim, k=1))
    assert sorted(zip(i.tolist(), j.tolist(), strict=True)) == sorted(
        zip(bi.tolist(), bj.tolist(), strict=True)
    )
    assert np.all(i < j)


def test_spatial_order_is_a_permutation() -> None:
    """Morton order: a permutation that keeps neighbours close in index."""
    rng = np.random.default_rng(4)
    x, y = rng.uniform(0, 1, 1000), rng.uniform(0, 1, 1000)
    p = spatial_order(x, y, 0.05)
    assert np.array_equal(np.sort(p), np.arange(1000))
    jump = np.hypot(np.diff(x[p]), np.diff(y[p]))
    assert np.median(jump) < 0.1 < np.median(np.hypot(np.diff(x), np.diff(y)))


def test_radius_scaling_walls_and_diagnostics(table: MaterialTable) -> None:
    """scale_radii updates mass; walls feel the growth; removal stops their force at once."""
    x = np.array([0.5, 2.5, 4.5]) * R
    st = DemState.from_arrays(x, np.full(3, 0.5 * R), np.full(3, 0.5 * R))
    sim = Simulation(st, table, damping=0.7)
    bottom = sim.add_wall(-R, 0.0, 6 * R, 0.0)
    m0 = st.mass.copy()
    sim.scale_radii(1.02)
    assert np.allclose(st.mass, m0 * 1.02**2, rtol=1e-12)
    f = sim.wall_forces()
    assert f[bottom, 1] < 0.0  # pushed down by the grown discs
    assert np.all(sim.contact_counts() == 1)  # each disc touches the wall only
    assert np.all(sim.contact_counts(walls=False) == 0)
    assert sim.mean_wall_stress() > 0.0
    assert sim.strain_energy() > 0.0
    assert sim.unbalanced_force_ratio() > 0.0
    sim.remove_walls([bottom])
    assert np.all(sim.wall_forces() == 0.0)
    sim.run(10)
    assert st.vy.max() < 1.0  # released, no wall force any more: free flight only
    c = sim.contacts()
    assert c["i"].size == 0


def test_from_config_uses_engine_section(table: MaterialTable) -> None:
    """Damping from Q_s (eq 15), safety factor and skin ratio taken from the config."""
    st = DemState.from_arrays([0.0, 2.0 * R], [0.0, 0.0], [R, R])
    cfg = EngineConfig(quality_factor=100.0, safety_factor=0.5, skin_ratio=0.2)
    sim = Simulation.from_config(st, table, cfg, window_max=30)
    assert sim.damping == damping_from_quality(100.0)
    assert np.isclose(sim.dt, 0.5 * sim.critical_timestep(), rtol=1e-12)
    assert sim.window_max == 30
    assert sim._fp[2] == 0.2 * R


PUBLIC_API = {
    "run", "dt", "step", "time", "damping", "window_max", "n_rebuilds", "from_config",
    "from_state", "get_state", "install_bonds", "candidate_pairs", "add_wall",
    "set_wall_velocity", "remove_walls", "wall_positions", "wall_forces", "wall_contact_counts",
    "wall_stress", "mean_wall_stress", "scale_radii", "set_radii", "contact_counts",
    "kinetic_energy", "strain_energy", "unbalanced_force_ratio", "critical_timestep", "contacts",
    "crack_counts", "drain_cracks", "drain_taps",
}  # fmt: skip
"""Public names of ``Simulation`` before it was split into mixins (docs/engine.md, module map)."""


def test_split_keeps_the_public_api(table: MaterialTable) -> None:
    """Every public method and property of the one-class Simulation is still there, callable
    from the class the package exports, and each concept lives in its own module."""
    import mcsflow.engine.simulation as simulation_module
    from mcsflow.engine import CRACK_COLUMNS, TAP_COLUMNS

    public = {k for k in dir(Simulation) if not k.startswith("_")}
    assert public >= PUBLIC_API, sorted(PUBLIC_API - public)
    assert simulation_module.pairs_within is pairs_within  # old import path still works
    assert simulation_module.CRACK_COLUMNS is CRACK_COLUMNS
    assert simulation_module.TAP_COLUMNS is TAP_COLUMNS
    owner = {k: next(c for c in Simulation.__mro__ if k in vars(c)).__module__ for k in public}
    assert owner["drain_taps"] == "mcsflow.engine.events"
    assert owner["critical_timestep"] == "mcsflow.engine.diagnostics"
    assert owner["add_wall"] == "mcsflow.engine.bodies"
    assert owner["get_state"] == "mcsflow.engine.restart"
    assert owner["run"] == "mcsflow.engine.simulation"
    st = DemState.from_arrays([0.0, 2.0 * R], [0.0, 0.0], [R, R])
    sim = Simulation(st, table, damping=0.7)
    sim.run(3)
    assert sim.step == 3 and sim.time == 3 * sim.dt
