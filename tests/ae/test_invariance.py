"""The catalog is a property of the physics, not of the numbering or the frame (eq 17).

A hand-built model: 12 discs (0, 1, 2 the seeds of one crystal), 2 walls, contacts with forces
that obey action = reaction, two cracks (A: crystal-disc 3 at step 0; B: 3-5 at step 4) that
form one event through body 3, and a contact (3, 8) that closes during A's window.  The taps
are written as the engine writes them: every contact of every member disc of both source
bodies, from the source's side, offsets 0..W_max, reference = force just before the break (0
for a contact that forms later).  The catalog must be identical, to 1e-12 relative, when

* the discs are renumbered by a random permutation (body ids with them, the crack's two
  discs swapped, the rows of each crack shuffled), and
* the whole model is rotated by 0.7 rad and translated by (0.05, -0.03) m: scalars unchanged,
  the tensor rotated (M' = Q M Q^T) and the centre moved with the model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mcsflow.ae.run import analyse_run
from mcsflow.ae.synthetic import write_store
from mcsflow.config.ae import AEConfig

N_DISC = 12
CRYSTAL = (0, 1, 2)
W = 15
T_END = 30
CFG = AEConfig(window="steps", window_steps=6, cluster="shared_disc")
SCALARS = ("m0", "mw", "m1", "m2", "source_type", "energy", "me", "antisym_ratio")


def _model(rng: np.random.Generator) -> dict[str, object]:
    """Contacts (p, q, first step present) and force/point histories on steps -1..T_END."""
    pos = rng.uniform(0.0, 1e-3, (N_DISC, 2))
    pairs = [(0, 3), (1, 3), (2, 4), (0, 6), (1, 7), (3, 5), (3, 9), (5, 10), (5, 11), (4, 2)]
    pairs = [(min(p, q), max(p, q)) for p, q in pairs]
    pairs = list(dict.fromkeys(pairs))
    first = {pq: -1 for pq in pairs}
    pairs.append((3, 8))
    first[(3, 8)] = 2  # closes a gap at step 2, inside crack A's window
    walls = [(2, -1), (11, -2)]  # (disc, -1 - wall)
    for w_ in walls:
        first[w_] = -1
    steps = np.arange(-1, T_END + 1)
    hist = {}
    for key in [*pairs, *walls]:
        f0 = rng.normal(0.0, 300.0, 2)
        slope = rng.normal(0.0, 40.0, 2)
        wig = rng.normal(0.0, 20.0, 2)
        t = steps[:, None].astype(float)
        force = f0 + slope * np.minimum(t + 1, 9) + wig * np.sin(0.7 * t)  # on key[1]
        force[steps < first[key]] = 0.0
        a = pos[key[0]]
        b = pos[key[1]] if key[1] >= 0 else a + rng.normal(0.0, 1e-4, 2)
        pt = 0.5 * (a + b) + 1e-6 * np.sin(0.3 * t) * np.array([1.0, -0.5])
        hist[key] = (force, pt)
    return {"pos": pos, "pairs": pairs, "walls": walls, "first": first, "hist": hist}


def _body(d: int) -> int:
    return N_DISC if d in CRYSTAL else d


def _taps_of(model: dict[str, object], crack: int, step: int, bodies: set[int]) -> list[dict]:
    """Rows of one crack: contacts of every member disc of its source bodies, source side."""
    hist = model["hist"]
    first = model["first"]
    rows = []
    members = [d for d in range(N_DISC) if _body(d) in bodies]
    for key, (force_on_hi, pt) in hist.items():
        lo, hi = key
        for src, oth, sign in ((lo, hi, -1.0), (hi, lo, 1.0)):
            if src < 0 or src not in members:
                continue
            on_src = sign * force_on_hi  # wall rows: key = (disc, wall), force is on the disc
            if hi < 0:
                on_src = force_on_hi
            start = max(first[key] - step, 0)
            ref = on_src[step] if first[key] < step else np.zeros(2)  # index step = time step-1
            for off in range(start, W + 1):
                k = step + off + 1
                rows.append(
                    {
                        "crack": crack,
                        "source": src,
                        "other": oth,
                        "body": _body(src),
                        "other_body": _body(oth) if oth >= 0 else oth,
                        "offset": off,
                        "fx": on_src[k, 0],
                        "fy": on_src[k, 1],
                        "cx": pt[k, 0],
                        "cy": pt[k, 1],
                        "ref_fx": ref[0],
                        "ref_fy": ref[1],
                    }
                )
    return rows


def _store(path: Path, perm: np.ndarray, q: np.ndarray, shift: np.ndarray, seed: int) -> None:
    rng = np.random.default_rng(seed)
    model = _model(np.random.default_rng(5))
    cracks = [(0, 0, 3), (4, 3, 5)]  # (step, disc_i, disc_j)
    rows: list[dict] = []
    counts = []
    for c, (step, i, j) in enumerate(cracks):
        r = _taps_of(model, c, step, {_body(i), _body(j)})
        rng.shuffle(r)
        rows += r
        counts.append(len(r))

    def pd(d: np.ndarray) -> np.ndarray:
        return np.where(d >= 0, perm[np.clip(d, 0, N_DISC - 1)], d)

    def pb(b: np.ndarray) -> np.ndarray:  # crystal body: a new id beyond the discs
        return np.where(b == N_DISC, 7000 + perm[0], pd(b))

    col = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    f = np.stack([col["fx"], col["fy"]], 1) @ q.T
    p = np.stack([col["cx"], col["cy"]], 1) @ q.T + shift
    rf = np.stack([col["ref_fx"], col["ref_fy"]], 1) @ q.T
    taps = {
        "crack": col["crack"].astype(np.int64),
        "source": pd(col["source"]).astype(np.int64),
        "other": pd(col["other"]).astype(np.int64),
        "body": pb(col["body"]).astype(np.int64),
        "other_body": pb(col["other_body"]).astype(np.int64),
        "offset": col["offset"].astype(np.int32),
        "fx": f[:, 0].copy(),
        "fy": f[:, 1].copy(),
        "cx": p[:, 0].copy(),
        "cy": p[:, 1].copy(),
        "ref_fx": rf[:, 0].copy(),
        "ref_fy": rf[:, 1].copy(),
    }
    pos = model["pos"]
    di = np.array([c[1] for c in cracks])
    dj = np.array([c[2] for c in cracks])
    swap = rng.random(2) < 0.5
    di, dj = np.where(swap, dj, di), np.where(swap, di, dj)
    xy = 0.5 * (pos[[c[1] for c in cracks]] + pos[[c[2] for c in cracks]]) @ q.T + shift
    n = len(cracks)
    step = np.array([c[0] for c in cracks], dtype=np.int64)
    cr = {
        "step": step,
        "time": step * 1e-8,
        "x": xy[:, 0].copy(),
        "y": xy[:, 1].copy(),
        "bond": np.arange(n, dtype=np.int64),
        "disc_i": pd(di).astype(np.int64),
        "disc_j": pd(dj).astype(np.int64),
        "mode": np.array([1, 2], np.int8),
        "bond_class": np.zeros(n, np.int8),
        "fn": np.zeros(n),
        "fs": np.zeros(n),
        "moment": np.zeros(n),
        "radius_i": np.full(n, 1e-4),
        "radius_j": np.full(n, 1e-4),
        "shear_wave_speed": np.full(n, 500.0),
        "bond_energy": np.array([2e-6, 5e-6]),
        "body_i": pb(np.array([_body(d) for d in di])).astype(np.int64),
        "body_j": pb(np.array([_body(d) for d in dj])).astype(np.int64),
        "tap_start": np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64),
        "tap_count": np.array(counts, dtype=np.int64),
    }
    write_store(path, cr, taps, W, 1e-8)


def _rot(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> xr.Dataset:
    path = tmp_path_factory.mktemp("inv") / "ref.zarr"
    _store(path, np.arange(N_DISC), np.eye(2), np.zeros(2), seed=1)
    ev = analyse_run(path, CFG, workers=0, write=False)
    assert ev.sizes["event"] == 1 and int(ev.n_cracks[0]) == 2
    assert int(ev.n_bodies[0]) == 3  # the crystal, disc 3, disc 5
    assert float(ev.m0[0]) > 0.0
    return ev


def _close(a: xr.Dataset, b: xr.Dataset, names: tuple[str, ...]) -> None:
    for k in names:
        np.testing.assert_allclose(b[k].values, a[k].values, rtol=1e-12, atol=0.0, err_msg=k)


def test_catalog_does_not_depend_on_the_numbering(reference: xr.Dataset, tmp_path: Path) -> None:
    for seed in range(4):
        perm = np.random.default_rng(100 + seed).permutation(N_DISC)
        _store(tmp_path / f"p{seed}.zarr", perm, np.eye(2), np.zeros(2), seed=seed + 10)
        ev = analyse_run(tmp_path / f"p{seed}.zarr", CFG, workers=0, write=False)
        _close(reference, ev, (*SCALARS, "mxx", "mxy", "myx", "myy", "x", "y"))
        for k in ("peak_step", "end_step", "n_contacts", "n_bodies", "truncated"):
            assert int(ev[k][0]) == int(reference[k][0]), k


def test_catalog_does_not_depend_on_the_frame(reference: xr.Dataset, tmp_path: Path) -> None:
    q, shift = _rot(0.7), np.array([0.05, -0.03])
    _store(tmp_path / "rot.zarr", np.arange(N_DISC), q, shift, seed=3)
    ev = analyse_run(tmp_path / "rot.zarr", CFG, workers=0, write=False)
    _close(reference, ev, SCALARS)
    m = reference[["mxx", "mxy", "myx", "myy"]].to_array().values[:, 0].reshape(2, 2)
    want = q @ m @ q.T
    got = ev[["mxx", "mxy", "myx", "myy"]].to_array().values[:, 0].reshape(2, 2)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12 * np.abs(m).max())
    c = q @ np.array([float(reference.x[0]), float(reference.y[0])]) + shift
    np.testing.assert_allclose([float(ev.x[0]), float(ev.y[0])], c, rtol=1e-12)
    assert int(ev.peak_step[0]) == int(reference.peak_step[0])
