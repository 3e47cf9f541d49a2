"""End-to-end genesis at scale 0.1 (5 mm x 10 mm, about 2,000 particles) and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from mcsflow.cli import app
from mcsflow.config import load_study
from mcsflow.specimen.build import Specimen, build_specimen, load_specimen

STUDY = Path(__file__).resolve().parents[2] / "workflows" / "typical_conditions.toml"


@pytest.fixture(scope="module")
def spec() -> Specimen:
    return build_specimen(load_study(STUDY), scale=0.1, seed=11)


def test_counts_near_paper_scaled(spec: Specimen) -> None:
    # paper at scale 1: 165,244 sand discs and 33,955 seeds; scale 0.1 holds 1 % of the area
    assert abs(spec.n_sand / 1652.44 - 1) < 0.05
    assert abs(spec.n_seeds / 339.55 - 1) < 0.10
    assert spec.n_crystals >= 3


def test_calcite_fraction_target(spec: Specimen) -> None:
    assert abs(spec.calcite_fraction() - 0.031) <= 0.002


def test_isotropic_stress_installed(spec: Specimen) -> None:
    final = spec.attrs["packing"]["final"]
    # the wall servo's target is 0.05 MPa; the config allows 50 %, the specimens reach it
    # within 10 % (seeds 1, 2, 3, 11 at scale 0.1: 54.0-58.9 kPa): 20 % is the bound here
    for k in ("stress_x", "stress_y"):
        assert abs(final[k] - 5e4) <= 0.2 * 5e4
    # growth in the fixed vessel reaches n_sand (up to the PSD sampling of whole discs)
    assert spec.attrs["packing"]["after_growth"]["porosity"] == pytest.approx(0.139, abs=0.005)


def test_relaxed_to_static_equilibrium(spec: Specimen) -> None:
    # stage 4 (friction, fixed spin, walls still) ends below both limits of the config
    pk = spec.attrs["packing"]
    assert pk["converged"] is True
    assert pk["final"]["ke_ratio"] < 1e-4 and pk["final"]["unbalanced_ratio"] < 1e-2
    assert pk["relaxation"]["start"]["unbalanced_ratio"] > 1e-2  # the hand-off was not static


# Porosity at scale 0.1 over seeds 1, 2, 3 and 11 (docs/specimen.md; remeasured 2026-12-18 with
# genesis on the engine): interior window 0.1259, 0.1328, 0.1378, 0.1361 (mean 0.1331, sd
# 0.0053), whole box 0.1448, 0.1462, 0.1458, 0.1478. Below the 0.139 target at this scale: the
# interior window (2.6 x 7.6 mm) holds a few hundred discs, so one specimen scatters by ±0.005,
# and the mean sits 0.006 under the target, where scale 1 is on it (interior 0.1387).
POROSITY_SEEDS = (1, 2, 3)
INTERIOR_MEAN, INTERIOR_SD = 0.1331, 0.0053


@pytest.fixture(scope="module")
def more_seeds(spec: Specimen) -> list[Specimen]:
    study = load_study(STUDY)
    return [spec] + [build_specimen(study, scale=0.1, seed=s) for s in POROSITY_SEEDS]


def test_porosity_over_seeds_and_the_wall_layer(more_seeds: list[Specimen]) -> None:
    """Interior porosity (inset 2 sand diameters from the walls) over four specimens: their
    mean within 3 standard errors of the measured mean (0.1331 ± 3 × 0.0053/2), which also
    holds the paper's 0.139 at its upper end; each specimen within 3 sd of it. The wall
    layer — the looser packing along the flat vessel walls, about two sand diameters deep,
    ten times more of the box at scale 0.1 than at scale 1 — makes every whole-box porosity
    larger than its interior one (by 0.0080-0.0190 for these four)."""
    interior = np.array([s.interior_porosity() for s in more_seeds])
    box = np.array([s.porosity() for s in more_seeds])
    assert abs(interior.mean() - INTERIOR_MEAN) <= 3 * INTERIOR_SD / 2
    assert np.all(np.abs(interior - INTERIOR_MEAN) <= 3 * INTERIOR_SD)
    assert abs(0.139 - INTERIOR_MEAN) <= 3 * INTERIOR_SD / 2 + 1e-4  # the target is inside
    layer = box - interior
    assert np.all((layer > 0.005) & (layer < 0.025)), layer


def test_psd_matches_table(spec: Specimen) -> None:
    assert np.max(np.abs(spec.psd_generated - spec.psd_target)) < 3.0


def test_bonds_are_classed_and_valid(spec: Specimen) -> None:
    b = spec.bonds
    assert np.all(b.i < b.j)
    assert np.all(b.bond_class == spec.material[b.i] + spec.material[b.j])
    same = (spec.clump[b.i] >= 0) & (spec.clump[b.i] == spec.clump[b.j])
    assert not np.any(same)
    c = b.counts()
    assert c["sand_sand"] > 0 and c["sand_calcite"] > 0
    assert np.all(b.ten > 0) and np.all(b.coh > 0)


def test_same_seed_same_specimen_and_a_line_per_stage(spec: Specimen) -> None:
    """The same seed gives the same specimen, whether or not its stages are logged; the log has
    one line per stage, naming what it made."""
    said: list[str] = []
    again = build_specimen(load_study(STUDY), scale=0.1, seed=11, log=said.append)
    assert np.array_equal(again.x, spec.x) and np.array_equal(again.radius, spec.radius)
    assert np.array_equal(again.bonds.ten, spec.bonds.ten)
    s = spec.summary()
    assert len(said) == 6 and all(line.startswith("genesis: ") for line in said)
    assert said[0].startswith(f"genesis: {s['sand_discs']} sand discs from the PSD (")
    assert said[1].startswith(f"genesis: {s['crystals']} calcite crystals of {s['calcite_seeds']}")
    assert f"porosity {s['porosity']:.4f} (" in said[4]
    assert said[5].startswith(f"genesis: {spec.bonds.i.size} parallel bonds (")


def test_dataset_round_trip(spec: Specimen) -> None:
    ds = spec.to_dataset()
    assert ds["x"].attrs["units"] == "m" and ds["bond_ten"].attrs["units"] == "Pa"
    back = Specimen.from_dataset(ds)
    assert np.array_equal(back.x, spec.x)
    assert back.bonds.counts() == spec.bonds.counts()
    assert back.summary()["porosity"] == pytest.approx(spec.summary()["porosity"])


def test_cli_generate_writes_store(tmp_path: Path) -> None:
    out = tmp_path / "s.zarr"
    res = CliRunner().invoke(
        app, ["generate", str(STUDY), "--out", str(out), "--scale", "0.1", "--seed", "3", "--json"]
    )
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert set(summary) == {
        "sand_discs", "calcite_seeds", "crystals", "porosity", "calcite_fraction", "bonds",
        "seconds",
    }  # fmt: skip
    assert set(summary["bonds"]) == {"sand_sand", "sand_calcite", "calcite_calcite"}
    tree = xr.open_datatree(out, engine="zarr", consolidated=False)
    assert tree.attrs["complete"] is True
    assert tree["specimen"]["radius"].attrs["units"] == "m"
    assert not (tmp_path / "s.zarr.partial").exists()
    spec = load_specimen(out)
    assert spec.n_sand == summary["sand_discs"]
    # the group and the root attrs validate against data_schemas/{specimen,run}.schema.json
    import jsonschema

    from mcsflow.io.validate import render_group
    from mcsflow.registry import schema_dir

    for group, name in (("specimen", "specimen"), ("/", "run")):
        schema = json.loads((schema_dir() / f"{name}.schema.json").read_text("utf-8"))
        jsonschema.validate(render_group(out, group), schema)


@pytest.mark.parametrize(
    ("args", "msg"),
    [
        (["--scale", "1.5"], "scale"),
        (["--scale", "0"], "scale"),
    ],
)
def test_cli_bad_arguments(tmp_path: Path, args: list[str], msg: str) -> None:
    res = CliRunner().invoke(app, ["generate", str(STUDY), "--out", str(tmp_path / "o"), *args])
    assert res.exit_code == 2
    assert msg in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def _study_with(tmp_path: Path, extra: str) -> Path:
    text = STUDY.read_text("utf-8")
    p = tmp_path / "study.toml"
    p.write_text(text + extra, encoding="utf-8")
    return p


@pytest.mark.parametrize(
    ("replace", "msg"),
    [
        (('psd = "default"', 'psd = "missing.csv"'), "no such PSD file"),
        (("r_min = 7.5e-5", "r_min = 6.0e-4"), "r_min"),
        (("gamma = 0.25", "gamma = 1.5"), "gamma"),
        (
            ("n_lab = 0.405\npore_filling = 0.182", "n_lab = 0.9\npore_filling = 0.95"),
            "cannot be packed",
        ),
    ],
)
def test_cli_bad_study_one_line(tmp_path: Path, replace: tuple[str, str], msg: str) -> None:
    text = STUDY.read_text("utf-8").replace(*replace)
    p = tmp_path / "study.toml"
    p.write_text(text, encoding="utf-8")
    res = CliRunner().invoke(app, ["generate", str(p), "--out", str(tmp_path / "o.zarr")])
    assert res.exit_code == 2, res.output
    # one error line, last; before it only the lines of the genesis stages that had finished
    *done, last = res.stderr.strip().splitlines()
    assert last.startswith("error: ") and msg in last and "Traceback" not in res.stderr
    assert all(line.startswith("genesis: ") for line in done)
    assert not (tmp_path / "o.zarr").exists()


def test_engine_state_hand_off(spec: Specimen) -> None:
    from mcsflow.specimen.build import to_engine_state

    st = to_engine_state(spec)
    assert st.n_discs == spec.x.size and st.n_clumps == spec.n_crystals
    assert st.n_walls == 4
    assert np.array_equal(st.clump, spec.clump)
    seeds = spec.material == 1
    assert np.allclose(st.density[seeds], spec.calcite_density)
    # vessel walls where packing left them: left/right vertical at x, bottom/top at y
    assert st.wall_x0[0] == st.wall_x1[0] == spec.walls[0]
    assert st.wall_y0[3] == st.wall_y1[3] == spec.walls[3]


@pytest.mark.slow
def test_build_simulation_holds_the_isotropic_stress(spec: Specimen) -> None:
    from mcsflow.specimen.build import build_simulation

    sim = build_simulation(spec, load_study(STUDY))
    assert sim.state.n_bonds == spec.bonds.i.size
    sim.run(200)
    # the engine sees the packed state in equilibrium at the installed stress (0.05 MPa +- 50 %)
    assert np.all(np.abs(sim.wall_stress() - 5e4) < 2.5e4)
    assert int(np.sum(sim.state.bond_state != 3)) == 0


def test_genesis_step_follows_the_engine_unless_packing_sets_its_own() -> None:
    from mcsflow.specimen.build import settle_params

    base = load_study(STUDY)
    fast = base.with_overrides(**{"engine.safety_factor": 1.25})
    pinned = fast.with_overrides(**{"packing.safety_factor": base.engine.safety_factor})
    assert settle_params(base).safety == base.engine.safety_factor == 0.8
    assert settle_params(fast).safety == 1.25
    # a study that loads at another step keeps the default study's genesis, every setting of it
    assert settle_params(pinned) == settle_params(base)
    with pytest.raises(ValueError, match="safety_factor"):
        base.with_overrides(**{"packing.safety_factor": 1.5})
