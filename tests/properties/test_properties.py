"""Properties that hold for all inputs (hypothesis, derandomised: the same examples every run).

- eigenvalues of symmetric 3x3 and 2x2 tensors (eqs 19-20, :mod:`mcsflow.ae.eigen`) against
  ``numpy.linalg.eigvalsh``, and their invariance (and that of M0, eq 18) under rotation;
- the run store: any sequence of appends and partial flushes reads back exactly the appended
  rows; any engine-state dict survives a checkpoint bit for bit.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mcsflow.ae.eigen import eig_sym2, eig_sym3
from mcsflow.ae.magnitude import scalar_moment
from mcsflow.io import RunStore, open_group
from tests.io.iohelpers import CONFIG_JSON, random_rows

SETTINGS = settings(
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=150,
    suppress_health_check=[HealthCheck.too_slow],
)
entry = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
scale = st.floats(-12, 12)
angle = st.floats(0.0, 2.0 * math.pi)


def _sym3(e: list[float], s: float) -> np.ndarray:
    a = np.array([[e[0], e[3], e[5]], [e[3], e[1], e[4]], [e[5], e[4], e[2]]])
    return a * 10.0**s


def _eig(m: np.ndarray) -> np.ndarray:
    return np.array(eig_sym3(m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[1, 2], m[0, 2]))


def _rotation(a: float, b: float, c: float) -> np.ndarray:
    """Z-Y-Z Euler rotation."""

    def rz(t: float) -> np.ndarray:
        return np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])

    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    return rz(a) @ ry @ rz(c)


# eigvalsh and eqs 19-20 each err by a few ulps of the largest entry: 1e-12 of it covers both
TOL = 1e-12


@SETTINGS
@given(st.lists(entry, min_size=6, max_size=6), scale)
def test_eig_sym3_matches_eigvalsh(e: list[float], s: float) -> None:
    m = _sym3(e, s)
    ref = np.linalg.eigvalsh(m)[::-1]
    got = _eig(m)
    big = np.abs(m).max()
    assert np.all(np.abs(got - ref) <= TOL * big)
    assert got[0] >= got[1] >= got[2]


@SETTINGS
@given(st.lists(entry, min_size=6, max_size=6), scale, angle, angle, angle)
def test_eigenvalues_and_m0_do_not_change_under_rotation(
    e: list[float], s: float, a: float, b: float, c: float
) -> None:
    m = _sym3(e, s)
    q = _rotation(a, b, c)
    turned = q @ m @ q.T
    big = np.abs(m).max()
    m1, m2, m3 = _eig(m)
    r1, r2, r3 = _eig((turned + turned.T) / 2)
    assert np.all(np.abs(np.array([r1, r2, r3]) - [m1, m2, m3]) <= 10 * TOL * big)
    m0 = scalar_moment(m1, m2, m3)
    assert abs(scalar_moment(r1, r2, r3) - m0) <= 10 * TOL * big
    # M0 is the Frobenius norm over sqrt 2: a rotation-free check of eq 18
    assert abs(m0 - np.linalg.norm(m) / math.sqrt(2.0)) <= 10 * TOL * big


@SETTINGS
@given(entry, entry, entry, scale, angle)
def test_eig_sym2_in_plane_rotation(mxx: float, myy: float, mxy: float, s: float, t: float) -> None:
    k = 10.0**s
    m = np.array([[mxx, mxy], [mxy, myy]]) * k
    q = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    r = q @ m @ q.T
    big = np.abs(m).max()
    ref = np.linalg.eigvalsh(m)[::-1]
    got = np.array(eig_sym2(m[0, 0], m[1, 1], m[0, 1]))
    turned = np.array(eig_sym2(r[0, 0], r[1, 1], 0.5 * (r[0, 1] + r[1, 0])))
    assert np.all(np.abs(got - ref) <= TOL * big)
    assert np.all(np.abs(turned - got) <= 10 * TOL * big)


@settings(derandomize=True, database=None, deadline=None, max_examples=5)
@given(
    st.sampled_from(["history", "cracks", "ae_taps"]),
    st.lists(st.tuples(st.integers(0, 45), st.booleans()), min_size=1, max_size=12),
    st.integers(0, 2**32 - 1),
)
def test_store_appends_read_back_exactly(
    group: str, batches: list[tuple[int, bool]], seed: int
) -> None:
    """Any batch sizes (0-45 rows, chunks of 16) with partial flushes (a checkpoint's short
    tail) between any of them: the group reads back the rows in order, nothing lost or doubled."""
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as tmp:
        store = RunStore.create(
            Path(tmp) / "r.zarr", config_json=CONFIG_JSON, seed=1, chunk_rows=16,
            shard_chunks={"ae_taps": 4},
        )  # fmt: skip
        store.set_group_attrs("ae_taps", window_max=20, timestep=1e-7)
        writer = store.writers[group]
        parts = []
        for n, partial in batches:
            part = random_rows(group, n, rng)
            writer.append(part)
            parts.append(part)
            if partial:
                writer.flush(partial=True)
        store.close()
        ds = open_group(store.path, group)
        for name in parts[0]:
            want = np.concatenate([p[name] for p in parts])
            got = ds[name].values
            assert got.dtype == want.dtype and got.tobytes() == want.tobytes(), name


state_arrays = st.dictionaries(
    st.from_regex(r"[a-z][a-z0-9_]{0,10}", fullmatch=True),
    hnp.arrays(
        dtype=st.sampled_from([np.float64, np.int64, np.int32, np.int8, np.bool_]),
        shape=hnp.array_shapes(min_dims=0, max_dims=2, min_side=0, max_side=7),
        elements=None,
    ),
    max_size=5,
)


@settings(derandomize=True, database=None, deadline=None, max_examples=5)
@given(state_arrays, st.integers(0, 10**9))
def test_checkpoint_round_trip_is_bitwise(state: dict[str, np.ndarray], step: int) -> None:
    """Any engine state (dtypes, 0-d to 2-d, empty, NaN/inf/−0 among the floats) comes back
    from a checkpoint with the same dtype, shape and bytes."""
    with tempfile.TemporaryDirectory() as tmp:
        store = RunStore.create(Path(tmp) / "r.zarr", config_json=CONFIG_JSON, seed=1)
        store.checkpoint(step, state, {"note": "x"})
        ck = store.load_checkpoint()
        assert ck is not None and ck.step == step and set(ck.state) == set(state)
        for key, arr in state.items():
            got = ck.state[key]
            assert got.dtype == arr.dtype and got.shape == arr.shape, key
            assert got.tobytes() == arr.tobytes(), key
