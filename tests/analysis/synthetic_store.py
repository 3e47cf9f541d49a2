"""A tiny finished run store with known answers, built without the DEM (docs/store-layout.md).

History: the analytic curve sigma = E0 eps (1 - eps / (2 eps_p)) (peak sigma_p = E0 eps_p / 2
at eps_p), cumulative cracks y = a + B exp(step / d) (clipped at 0, integers). Snapshots A-E
(plus ``peak`` and ``final``) on a 6 x 12 disc lattice whose contact forces cycle through
``FORCE_CYCLE`` (one zero-force contact, one wall contact). Events: Mw ~ N(MW_MU, MW_SIGMA).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from mcsflow.io import RunStore, write_group_atomic
from mcsflow.registry import group_specs

E0 = 2.84e9
EPS_P = 3.4e-3
SIGMA_P = E0 * EPS_P / 2
D_STEP = 5.0e-7  # strain per step
STEP_EVERY = 50
GROWTH = {"a": -3.0, "B": 3.0, "d": 2000.0}  # d in steps
MW_MU, MW_SIGMA = -6.7, 0.25
WIDTH, HEIGHT = 0.005, 0.010
FORCE_CYCLE = np.array([300.0, 1000.0, 2000.0, 3000.0])  # N: share in 0.5-2.5 kN = 0.5
MONITORING = (1.0e-3, 2.0e-3, 3.0e-3, 3.4e-3, 3.6e-3)


def history_rows(n_samples: int = 241) -> dict[str, np.ndarray]:
    """History rows of the analytic curve; the peak lies exactly on sample 136 (eps_p)."""
    step = np.arange(n_samples, dtype=np.int64) * STEP_EVERY
    strain = step * D_STEP
    stress = E0 * strain * (1.0 - strain / (2.0 * EPS_P))
    d = GROWTH["d"]
    total = np.maximum(np.round(GROWTH["a"] + GROWTH["B"] * np.exp(step / d)), 0).astype(np.int64)
    shear = total // 3
    tensile = total - shear
    n = n_samples
    return {
        "step": step,
        "time": step * 1e-8,
        "strain": strain,
        "stress": stress,
        "lateral_strain": strain * 0.2,
        "wall_top": HEIGHT - strain * HEIGHT / 2,
        "wall_bottom": strain * HEIGHT / 2,
        "cracks_tensile": tensile,
        "cracks_shear": shear,
        "kinetic_energy": np.zeros(n),
        "strain_energy": stress**2 / (2 * E0) * WIDTH * HEIGHT,
    }


def crack_rows(hist: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, np.ndarray]:
    """One crack row per increment of the cumulative count, at that sample's step."""
    total = hist["cracks_tensile"] + hist["cracks_shear"]
    inc = np.diff(total, prepend=0)
    steps = np.repeat(hist["step"], inc)
    n = steps.size
    mode = np.where(np.arange(n) % 3 == 2, 2, 1).astype(np.int8)
    k = np.arange(n, dtype=np.int64)
    return {
        "step": steps.astype(np.int64),
        "time": steps * 1e-8,
        "x": rng.uniform(0, WIDTH, n),
        "y": rng.uniform(0, HEIGHT, n),
        "bond": k,
        "disc_i": k,
        "disc_j": k + 1,
        "body_i": k,  # every source a free disc: body id = disc id
        "body_j": k + 1,
        "mode": mode,
        "bond_class": np.zeros(n, dtype=np.int8),
        "fn": np.ones(n),
        "fs": np.ones(n),
        "moment": np.zeros(n),
        "bond_energy": np.full(n, 1e-6),
        "radius_i": np.full(n, 1e-4),
        "radius_j": np.full(n, 1e-4),
        "shear_wave_speed": np.full(n, 500.0),
        "tap_start": np.zeros(n, dtype=np.int64),
        "tap_count": np.zeros(n, dtype=np.int64),
    }


def lattice(nx: int = 6, ny: int = 12) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Discs on a square lattice and their horizontal/vertical contacts, forces cycling."""
    r = WIDTH / (2 * nx)
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * 2 * r, (np.arange(ny) + 0.5) * 2 * r)
    x, y = gx.ravel(), gy.ravel()
    n = x.size
    discs = {
        "x": x,
        "y": y,
        "r": np.full(n, r),
        "rotation": np.zeros(n),
        "clump": np.full(n, -1, dtype=np.int64),
        "vx": np.zeros(n),
        "vy": np.zeros(n),
        "omega": np.zeros(n),
    }
    idx = np.arange(n).reshape(ny, nx)
    pairs = [(a, b) for a, b in zip(idx[:, :-1].ravel(), idx[:, 1:].ravel(), strict=True)]
    pairs += [(a, b) for a, b in zip(idx[:-1].ravel(), idx[1:].ravel(), strict=True)]
    i = np.array([p[0] for p in pairs], dtype=np.int64)
    j = np.array([p[1] for p in pairs], dtype=np.int64)
    f = FORCE_CYCLE[np.arange(i.size) % FORCE_CYCLE.size]
    ang = np.arctan2(y[j] - y[i], x[j] - x[i])
    fx, fy = -f * np.cos(ang), -f * np.sin(ang)
    cx, cy = (x[i] + x[j]) / 2, (y[i] + y[j]) / 2
    # one wall contact (bottom wall, index 2) under disc 0 and one open contact (zero force)
    i = np.append(i, [0, 1])
    j = np.append(j, [-3, 2])
    fx = np.append(fx, [0.0, 0.0])
    fy = np.append(fy, [1000.0, 0.0])
    cx = np.append(cx, [x[0], (x[1] + x[2]) / 2])
    cy = np.append(cy, [0.0, y[1]])
    contacts = {
        "i": i,
        "j": j,
        "fx": fx,
        "fy": fy,
        "cx": cx,
        "cy": cy,
        "bonded": (np.arange(i.size) % 2).astype(np.int8),
    }
    return discs, contacts


def events_dataset(n: int, crack_steps: np.ndarray, rng: np.random.Generator) -> xr.Dataset:
    """An ``events`` group following the registry: Mw ~ N(MW_MU, MW_SIGMA), one crack each."""
    specs = group_specs("events")
    start = np.sort(rng.choice(crack_steps, size=n)).astype(np.int64)
    data: dict[str, tuple[tuple[str, ...], np.ndarray]] = {}
    for name, spec in specs.items():
        data[name] = (spec.dims, np.zeros(n, dtype=spec.dtype))  # member: one per event
    mw = rng.normal(MW_MU, MW_SIGMA, n)
    m0 = 10 ** (1.5 * (mw + 6))
    values = {
        "start_step": start,
        "end_step": start + 20,
        "peak_step": start + 5,
        "start_time": start * 1e-8,
        "peak_time": (start + 5) * 1e-8,
        "x": rng.uniform(0, WIDTH, n),
        "y": rng.uniform(0, HEIGHT, n),
        "first_crack": np.arange(n, dtype=np.int64),
        "last_crack": np.arange(n, dtype=np.int64),
        "n_cracks": np.ones(n, dtype=np.int64),
        "n_tensile": np.ones(n, dtype=np.int64),
        "m0": m0,
        "mw": mw,
        "m1": m0,
        "m2": -m0,
        "member_start": np.arange(n, dtype=np.int64),
        "member_count": np.ones(n, dtype=np.int64),
        "member_crack": np.arange(n, dtype=np.int64),
        "energy": np.full(n, np.nan),
        "me": np.full(n, np.nan),
    }
    for name, v in values.items():
        data[name] = (specs[name].dims, v.astype(specs[name].dtype))
    return xr.Dataset(data)


def build_store(
    path: Path,
    *,
    rng: np.random.Generator,
    events: int | None = 400,
    complete: bool = True,
    snapshots: bool = True,
) -> Path:
    """Write the synthetic run store at ``path``; ``events=None`` leaves out the events group."""
    cfg = json.dumps(
        {"study": {"name": "synthetic"}, "loading": {"monitoring_strains": MONITORING}}
    )
    store = RunStore.create(path, config_json=cfg, seed=1, chunk_rows=64)
    store.set_group_attrs("ae_taps", window_max=4, timestep=1e-8)
    hist = history_rows()
    store.history.append(hist)
    cracks = crack_rows(hist, rng)
    store.cracks.append(cracks)
    spec = xr.Dataset(
        {
            "wall_left": ((), np.float64(0.0)),
            "wall_right": ((), np.float64(WIDTH)),
            "wall_bottom": ((), np.float64(0.0)),
            "wall_top": ((), np.float64(HEIGHT)),
        }
    )
    store.write_group("specimen", spec)
    if snapshots:
        discs, contacts = lattice()
        targets = dict(zip("ABCDE", MONITORING, strict=True))
        targets.update({"peak": EPS_P, "final": float(hist["strain"][-1])})
        for name, eps in targets.items():
            k = int(np.nonzero(hist["strain"] >= eps - 1e-15)[0][0])
            store.write_snapshot(
                name,
                discs=discs,
                contacts=contacts,
                step=int(hist["step"][k]),
                time=float(hist["time"][k]),
                strain=float(hist["strain"][k]),
                stress=float(hist["stress"][k]),
            )
    if events:
        write_group_atomic(path, "events", events_dataset(events, cracks["step"], rng))
    if complete:
        store.close(complete=True)
    else:
        store.close()
    return path
