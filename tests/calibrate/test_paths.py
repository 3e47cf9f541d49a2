"""Ensembles over loading paths (``--paths P``): every seed on P paths, each member told its
path through ``study.perturbation``, and the pooled spread between the paths of one specimen.
The members here are synthetic (no DEM): the machinery, on an in-process Dask cluster."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mcsflow.calibrate.ensemble import (
    ensemble_dataset,
    member_store,
    members_for,
    path_study,
    run_ensemble,
    summarise,
)
from mcsflow.calibrate.stats import describe, describe_grouped, pooled_within
from mcsflow.config import load_study

STUDY = Path(__file__).resolve().parents[2] / "workflows" / "typical_conditions.toml"
SEEDS = [20260101, 20260102, 20260103]


def _record(seed: int, path: int) -> dict[str, Any]:
    """A member whose σ_p is set by its seed (0.3 MPa apart) and moved by its path."""
    sp = 4.0e6 + 3.0e5 * (seed - SEEDS[0]) + 2.0e4 * path * (-1) ** seed
    rec: dict[str, Any] = {"seed": seed, "path": path, "status": "ok", "store": ""}
    rec |= {"peak_stress": sp, "modulus": 1.3e9 + 1e6 * path, "peak_strain": 3.5e-3}
    rec |= {"cracks_tensile": 10, "cracks_shear": 2, "events": 8, "mw_mu": -6.8}
    rec |= {"mw_sigma": 0.28, "b_value": 1.6, "wall_time": 1.0}
    strain = np.linspace(0.0, 5e-3, 20)
    return rec | {"curve_strain": strain.tolist(), "curve_stress": (sp * strain / 5e-3).tolist()}


def synthetic_member(study: Any, seed: int, store: str, threads: int) -> dict[str, Any]:
    """Stands in for ``run_member``: the path comes from the study, as a real member reads it;
    a member sent to another store than its own fails."""
    path = int(study.study.perturbation)
    if Path(store) != member_store(Path(store).parent, seed, path):
        raise RuntimeError(f"seed {seed} path {path} sent to {store}")
    return _record(int(seed), path) | {"store": store}


def test_members_stores_and_paths() -> None:
    study = load_study(STUDY)
    assert members_for(study, SEEDS[:2], 3) == [
        (SEEDS[0], 0), (SEEDS[0], 1), (SEEDS[0], 2), (SEEDS[1], 0), (SEEDS[1], 1), (SEEDS[1], 2),
    ]  # fmt: skip
    assert members_for(study, SEEDS[:2]) == [(SEEDS[0], 0), (SEEDS[1], 0)]
    from2 = study.with_overrides(**{"study.perturbation": 2})
    assert members_for(from2, SEEDS[:1], 2) == [(SEEDS[0], 2), (SEEDS[0], 3)]
    out = Path("ens")
    assert member_store(out, 7) == out / "seed-7.zarr"  # path 0: the name of a plain ensemble
    assert member_store(out, 7, 2) == out / "seed-7-path-2.zarr"
    assert path_study(study, 0) is study
    assert path_study(study, 4).study.perturbation == 4


def test_pooled_spread_is_the_within_group_std() -> None:
    v = np.array([1.0, 3.0, 10.0, 14.0, 7.0, np.nan])
    g = np.array([0, 0, 1, 1, 2, 2])  # group 2 has one finite value: it adds nothing
    d = pooled_within(v, g)
    assert d["groups"] == 2 and d["dof"] == 2
    assert d["std"] == pytest.approx(math.sqrt((2.0 + 8.0) / 2.0), rel=1e-15)
    assert math.isnan(pooled_within(np.array([1.0, 2.0]), np.array([0, 1]))["std"])


def test_grouped_interval_comes_from_the_specimens_means() -> None:
    from scipy import stats

    v = np.array([1.0, 3.0, 10.0, 14.0, 7.0, np.nan])
    g = np.array([0, 0, 1, 1, 2, 2])  # group means 2, 12, 7 (the NaN is left out)
    d = describe_grouped(v, g)
    assert d["specimens"] == 3 and d["n"] == 5
    assert d["mean"] == pytest.approx(7.0, rel=1e-15)  # of the group means, not of the members
    assert d["specimen_std"] == pytest.approx(5.0, rel=1e-15)
    assert d["std"] == pytest.approx(float(np.std(v[:5], ddof=1)), rel=1e-15)
    half = stats.t.ppf(0.975, 2) * 5.0 / math.sqrt(3.0)
    assert d["ci95"] == pytest.approx([7.0 - half, 7.0 + half], rel=1e-12)
    # the same members counted as independent give an interval about twice as narrow here
    lo, hi = describe(v)["ci95"]
    assert hi - lo < 0.6 * (2 * half)
    one = describe_grouped(np.array([1.0, 2.0]), np.array([5, 5]))
    assert one["specimens"] == 1 and one["mean"] == 1.5 and all(map(math.isnan, one["ci95"]))
    none = describe_grouped(np.array([np.nan]), np.array([5]))
    assert none["specimens"] == 0 and none["n"] == 0


def test_ensemble_over_paths_on_dask(tmp_path: Path) -> None:
    from dask.distributed import Client

    study = load_study(STUDY).with_overrides(**{"geometry.scale": 0.1})
    out = tmp_path / "ens"
    lines: list[str] = []
    with Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as c:
        res = run_ensemble(
            study, SEEDS, out, c, paths=2, member_fn=synthetic_member, log=lines.append,
            figure=False,
        )  # fmt: skip
    ds = res.dataset
    assert ds["seed"].values.tolist() == [s for s in SEEDS for _ in range(2)]
    assert ds["path"].values.tolist() == [0, 1] * 3
    assert all(f"seed {s} path {p}:" in "\n".join(lines) for s in SEEDS for p in (0, 1))
    s = res.summary
    assert s["members"] == s["ok"] == 6 and s["paths"] == [0, 1] * 3
    # each seed's two paths are 2e4 Pa apart: pooled std sqrt(3 * (1e4² + 1e4²) / 3) = 1.414e4
    spread = s["path_spread"]
    assert spread["peak_stress"]["std"] == pytest.approx(math.sqrt(2.0) * 1e4, rel=1e-9)
    assert spread["peak_stress"]["groups"] == 3 and spread["peak_stress"]["dof"] == 3
    assert spread["modulus"]["std"] == pytest.approx(math.sqrt(0.5) * 1e6, rel=1e-9)
    # the ensemble's own std mixes the seeds' 0.3 MPa steps into it
    assert s["peak_stress"]["std"] > 10 * spread["peak_stress"]["std"]
    # mean and interval come from the three seeds' means (each seed: its two paths' mean)
    seed_means = [np.mean([_record(sd, p)["peak_stress"] for p in (0, 1)]) for sd in SEEDS]
    want = describe(np.array(seed_means))
    got = s["peak_stress"]
    assert got["specimens"] == 3 and got["n"] == 6
    assert got["mean"] == pytest.approx(want["mean"], rel=1e-15)
    assert got["specimen_std"] == pytest.approx(want["std"], rel=1e-12)
    assert got["ci95"] == pytest.approx(want["ci95"], rel=1e-12)
    assert any("from the means of the 3 specimens' paths" in ln for ln in res.lines())
    assert any("spread between the loading paths of one specimen (3 specimens)" in ln
               for ln in res.lines())  # fmt: skip


def test_one_path_has_no_path_spread() -> None:
    study = load_study(STUDY)
    ds = ensemble_dataset([_record(s, 0) for s in SEEDS], study)
    s = summarise(ds)
    assert "path_spread" not in s and s["paths"] == [0, 0, 0]
    assert not any("loading paths" in ln for ln in _lines(ds, s))


def _lines(ds: Any, s: dict[str, Any]) -> list[str]:
    from mcsflow.calibrate.ensemble import EnsembleResult

    return EnsembleResult(Path("."), ds, s).lines()


def test_cli_passes_paths_and_prints_the_spread(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import contextlib
    import json

    from typer.testing import CliRunner

    import mcsflow.calibrate.cluster as cluster
    import mcsflow.calibrate.ensemble as ens
    from mcsflow.cli import app

    calls: list[dict[str, Any]] = []

    def fake_run(study: Any, seeds: list[int], out: Path, client: Any, **kw: Any) -> Any:
        calls.append({"seeds": list(seeds)} | kw)
        recs = [_record(s, p) for s, p in members_for(study, seeds, kw["paths"])]
        ds = ensemble_dataset(recs, study)
        return ens.EnsembleResult(out, ds, summarise(ds, out))

    monkeypatch.setattr(ens, "run_ensemble", fake_run)
    monkeypatch.setattr(cluster, "dask_client", lambda spec: contextlib.nullcontext(None))
    args = ["ensemble", str(STUDY), "--seeds", "2", "--paths", "3", "--out", str(tmp_path / "e")]
    r = CliRunner().invoke(app, [*args, "--json"])
    assert r.exit_code == 0, r.stderr
    assert calls[0]["paths"] == 3 and calls[0]["seeds"] == [20260101, 20260102]
    line = json.loads(r.stdout.strip().splitlines()[-1])
    assert line["members"] == 6 and line["path_spread"]["peak_stress"]["groups"] == 2
    r = CliRunner().invoke(app, [*args[:-3], "0", "--out", str(tmp_path / "f")])
    assert r.exit_code == 2 and "--paths" in r.stderr


def test_finished_members_are_read_once_and_not_rerun(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dask.distributed import Client

    import mcsflow.calibrate.ensemble as ens

    study = load_study(STUDY).with_overrides(**{"geometry.scale": 0.1})
    out = tmp_path / "ens"
    reads: list[tuple[str, int, int]] = []

    def fake_read(store: Path, member: Any, seed: int) -> dict[str, Any] | None:
        """Path 0 of every seed is finished; the study asked about is that path's."""
        path = int(member.study.perturbation)
        assert store == member_store(out, seed, path)
        reads.append((store.name, seed, path))
        return _record(seed, 0) if path == 0 else None

    monkeypatch.setattr(ens, "read_record", fake_read)
    finished = ens.finished_members(study, SEEDS, out, 2)
    assert sorted(finished) == [(s, 0) for s in SEEDS] and len(reads) == 6
    assert finished[SEEDS[1], 0]["peak_stress"] == _record(SEEDS[1], 0)["peak_stress"]
    with Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as c:
        res = run_ensemble(
            study, SEEDS, out, c, paths=2, member_fn=synthetic_member, figure=False,
            finished=finished,
        )  # fmt: skip
    assert len(reads) == 6  # given ``finished``, run_ensemble reads no record again
    s = res.summary
    assert s["members"] == s["ok"] == 6 and s["reused"] == 3
    assert res.dataset["path"].values.tolist() == [0, 1] * 3
    # without a client, finished members are enough; a pending one is a one-line error
    done = {m: _record(*m) for m in members_for(study, SEEDS, 2)}
    res = run_ensemble(study, SEEDS, out, None, paths=2, figure=False, finished=done)
    assert res.summary["reused"] == 6
    with pytest.raises(ValueError, match=f"seed {SEEDS[0]} path 1 is not finished"):
        run_ensemble(study, SEEDS, out, None, paths=2, figure=False, finished=finished)


def test_band_figure_colours_the_paths_by_specimen(tmp_path: Path) -> None:
    from mcsflow.calibrate.figures import band_figure, member_colors

    study = load_study(STUDY)
    recs = [_record(s, p) for s, p in members_for(study, SEEDS, 2)]
    ds = ensemble_dataset(recs, study)
    colors = member_colors(ds)
    assert colors == ["C0", "C0", "C1", "C1", "C2", "C2"]
    assert member_colors(ensemble_dataset([_record(s, 0) for s in SEEDS], study)) is None
    png = band_figure(ds, tmp_path / "band.png")
    assert png.stat().st_size > 10_000
