"""Study configuration: defaults, validation errors with key paths, schema freshness."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

from mcsflow.config import Study, load_study
from mcsflow.config.schema import SCHEMA_NAME, render
from mcsflow.errors import ConfigError
from mcsflow.registry import schema_dir


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "study.toml"
    p.write_text(text)
    return p


def test_empty_file_gives_defaults(tmp_path: Path) -> None:
    s = load_study(_write(tmp_path, ""))
    assert s.composition.n_lab == 0.405
    assert s.engine.alpha == pytest.approx(0.0157, abs=5e-5)
    assert s.base_dir == str(tmp_path.resolve())
    with pytest.raises(Exception, match="frozen"):
        s.geometry.width = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[composition]\nn_lab = 1.5\n", r"composition\.n_lab: Input should be less than 1"),
        ("[composition]\nn_lab = 0\n", r"composition\.n_lab: Input should be greater than 0"),
        ("[composition]\nporosity = 0.3\n", r"composition\.porosity: unknown key"),
        ("[nonsense]\na = 1\n", r"nonsense: unknown key"),
        ("[geometry]\nwidth = 'wide'\n", r"geometry\.width: Input should be a valid number"),
        ("[geometry]\nwidth = -0.05\n", r"geometry\.width: Input should be greater than 0"),
        ("[calcite]\nr_min = 6e-4\n", r"calcite: r_min \(0\.0006\) must be smaller than r_max"),
        ("[calcite]\nr_min = -1e-4\n", r"calcite\.r_min: Input should be greater than 0"),
        ("[calcite]\ngamma = 1.0\n", r"calcite\.gamma: Input should be less than 1"),
        ("[loading]\nplaten_speed = 0\n", r"loading\.platen_speed: Input should be greater"),
        (
            "[loading]\nrelax_steps = 1000\nrelax_time = 4e-5\n",
            r"loading: relax_steps and relax_time: give one of them",
        ),
        ("[loading]\nrelax_time = -1e-5\n", r"loading\.relax_time: Input should be greater"),
        ("[materials.sand_sand]\nemod = -1\n", r"materials\.sand_sand\.emod: Input should be"),
        ("[engine]\nquality_factor = -3\n", r"engine\.quality_factor: Input should be greater"),
    ],
)
def test_bad_values_name_the_key(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        load_study(_write(tmp_path, text))
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(tmp_path / "study.toml"))


def test_missing_and_malformed_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such study file"):
        load_study(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_study(_write(tmp_path, "[composition\n"))


def test_several_problems_are_counted(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"\(and 1 more problem\)"):
        load_study(_write(tmp_path, "[geometry]\nwidth = -1\nheight = -1\n"))


def test_overrides_are_validated(tmp_path: Path) -> None:
    s = load_study(_write(tmp_path, ""))
    assert s.with_overrides(**{"geometry.scale": 0.1}).geometry.scale == 0.1
    with pytest.raises(ConfigError, match=r"geometry\.scale"):
        s.with_overrides(**{"geometry.scale": 2.0})
    # an option the user did not give (None) changes nothing
    assert s.with_overrides(**{"geometry.scale": None, "study.seed": None}) is s
    half = s.with_overrides(**{"geometry.scale": 0.2, "study.seed": None})
    assert (half.geometry.scale, half.study.seed) == (0.2, s.study.seed)


def test_committed_schema_is_fresh() -> None:
    path = schema_dir() / SCHEMA_NAME
    assert path.read_text(encoding="utf-8") == render(), (
        "data_schemas/config.schema.json is stale: run python -m mcsflow.config.schema --write"
    )


def test_schema_accepts_defaults_and_rejects_unknown_keys() -> None:
    schema = json.loads((schema_dir() / SCHEMA_NAME).read_text())
    data = Study().model_dump(mode="json")
    data.pop("base_dir")
    jsonschema.validate(data, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"geometry": {"wdth": 1.0}}, schema)


def test_workflow_studies_load() -> None:
    """Every shipped workflow study loads and keeps the paper's typical conditions (Table 1:
    n_lab 0.405, pore filling 0.182, 50 x 100 mm) unless it says otherwise in its name."""
    studies = sorted((Path(__file__).parents[2] / "workflows").glob("*.toml"))
    assert any(p.name == "typical_conditions.toml" for p in studies)
    for p in studies:
        s = load_study(p)
        assert s.base_dir == str(p.parent.resolve()), p.name
        assert 0.0 < s.geometry.scale <= 1.0, p.name
        if p.name.startswith("typical_conditions"):
            assert (s.composition.n_lab, s.composition.pore_filling) == (0.405, 0.182), p.name
            assert (s.geometry.width, s.geometry.height) == (0.05, 0.10), p.name


def test_fast_study_is_the_calibrated_study_at_another_step() -> None:
    """``typical_conditions_calibrated_fast.toml`` differs from the calibrated study in the step,
    the relaxation's damping and the name only, and its genesis keeps the calibrated step, so it
    loads the calibrated study's specimens (a recalibration must be carried into both files)."""
    from mcsflow.specimen.build import packing_params, settle_params

    wf = Path(__file__).parents[2] / "workflows"
    cal = load_study(wf / "typical_conditions_calibrated.toml")
    fast = load_study(wf / "typical_conditions_calibrated_fast.toml")

    a, b = cal.model_dump(mode="json"), fast.model_dump(mode="json")
    changed = (
        ("study", "name"), ("engine", "safety_factor"),
        ("loading", "relax_damping"), ("packing", "safety_factor"),
    )  # fmt: skip
    for section, key in changed:
        assert b[section][key] != a[section][key], (section, key)
        b[section][key] = a[section][key]
    assert b == a  # nothing else differs
    assert (fast.engine.safety_factor, fast.loading.relax_damping) == (1.25, 0.7)
    assert settle_params(fast) == settle_params(cal)
    assert packing_params(fast) == packing_params(cal)


def test_relaxation_is_a_step_count_or_a_time() -> None:
    """relax_steps as given; relax_time as ceil(t / dt) steps, an exact multiple of dt not
    rounded up by one; a dump with relax_steps at its default and a time loads again."""
    from mcsflow.config.loading import LoadingConfig

    assert LoadingConfig(relax_steps=1280).relaxation_steps(3.3e-8) == 1280
    timed = LoadingConfig(relax_time=4.2e-5)
    assert timed.relaxation_steps(2.1e-8) == 2000  # 4.2e-5 / 2.1e-8 = 2000.0000000000002
    assert timed.relaxation_steps(2.0e-8) == 2100
    assert timed.relaxation_steps(3.3e-8) == 1273  # 1272.7: the time is reached, not cut short
    assert LoadingConfig.model_validate(timed.model_dump()) == timed
