"""Group JSON Schemas: generated from the registry, committed up to date, real stores validate."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import zarr
from iohelpers import rows

from mcsflow.errors import InputFileError
from mcsflow.io import RunStore, render_group, validate_store
from mcsflow.io.layout import GENERATED_SCHEMAS
from mcsflow.io.schemas import group_schema, main, stale_schemas
from mcsflow.registry import group_specs


def test_committed_schemas_are_current() -> None:
    assert stale_schemas() == [], "run: python -m mcsflow.io.schemas --write"
    assert main(["--check"]) == 0


def test_schema_lists_every_registry_variable() -> None:
    for group in GENERATED_SCHEMAS:
        if group == "run":
            continue
        props = group_schema(group)["properties"]["variables"]["properties"]
        assert list(props) == list(group_specs(group))


def test_layout_columns_are_registered() -> None:
    """The column names of docs/store-layout.md (the shared contract) are all registered."""
    assert set(group_specs("cracks")) >= {
        "step",
        "time",
        "x",
        "y",
        "bond",
        "disc_i",
        "disc_j",
        "body_i",
        "body_j",
        "bond_energy",
        "mode",
        "bond_class",
        "fn",
        "fs",
        "moment",
        "radius_i",
        "radius_j",
        "shear_wave_speed",
        "tap_start",
        "tap_count",
    }
    assert set(group_specs("ae_taps")) == {
        "crack",
        "source",
        "other",
        "body",
        "other_body",
        "offset",
        "fx",
        "fy",
        "cx",
        "cy",
        "ref_fx",
        "ref_fy",
    }
    assert {"stress", "lateral_strain", "wall_top", "cracks_shear"} <= set(group_specs("history"))
    assert {"x", "y", "r", "clump", "vx", "vy", "i", "j", "fx", "bonded"} <= set(
        group_specs("snapshots")
    )


def test_real_store_validates_and_breakage_is_found(store: RunStore) -> None:
    store.cracks.append(rows("cracks", 0, 40))
    store.history.append(rows("history", 0, 3))
    store.ae_taps.append(rows("ae_taps", 0, 70))
    store.close()
    assert validate_store(store.path) == []
    doc = render_group(store.path, "cracks")
    assert doc["variables"]["fn"] == {
        "dims": ["crack"],
        "dtype": "float64",
        "shape": [40],
        "attrs": {"units": "N", "long_name": group_specs("cracks")["fn"].long_name},
    }
    arr = zarr.open_array(str(store.path / "cracks" / "fn"), mode="r+")
    arr.attrs["units"] = "kN"
    zarr.open_array(str(store.path / "history" / "step"), mode="r+").resize((1,))
    problems = validate_store(store.path, strict=False)
    assert any(p.startswith("cracks: variables/fn/attrs/units") for p in problems), problems
    assert any("history: step: 1 rows, fewer than committed_rows=3" in p for p in problems)
    with pytest.raises(InputFileError, match="does not validate"):
        validate_store(store.path)


def test_missing_group_attr_and_extra_variable(store: RunStore) -> None:
    zarr.open_group(str(store.path), path="ae_taps", mode="r+").attrs.update({"timestep": "x"})
    g = zarr.open_group(str(store.path), path="cracks", mode="r+")
    g.create_array("bogus", shape=(0,), dtype="f8", dimension_names=["crack"])
    root = zarr.open_group(str(store.path), mode="r+")
    root.attrs.update({"seed": "seven"})
    problems = validate_store(store.path, strict=False)
    joined = "\n".join(problems)
    assert "ae_taps: attrs/timestep" in joined
    assert "cracks: variables: Additional properties are not allowed ('bogus'" in joined
    assert "/: attrs/seed" in joined
    assert json.loads(Path(store.path / "zarr.json").read_text())["attributes"]["seed"] == "seven"
    assert np.dtype(group_specs("ae_taps")["offset"].dtype) == np.int32
