"""`mcsflow bench engine`: JSON record on a small workload, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from mcsflow.cli import app


def test_bench_engine_json_small() -> None:
    """The JSON line has the documented keys and a self-checked, positive throughput."""
    res = CliRunner().invoke(app, ["bench", "engine", "--n", "400", "--steps", "20", "--json",
                                   "--threads", "1"])  # fmt: skip
    assert res.exit_code == 0, res.output
    rec = json.loads(res.output.strip().splitlines()[-1])
    assert set(rec) == {"n", "steps", "threads", "particle_steps_per_s", "contact_steps_per_s",
                        "contacts_per_particle"}  # fmt: skip
    assert rec["n"] == 400 and rec["steps"] == 20
    assert rec["particle_steps_per_s"] > 0 and rec["contacts_per_particle"] > 1.0


def test_bench_engine_bad_packing_is_one_line(tmp_path: Path) -> None:
    """A missing or malformed packing file: exit 2 and one stderr line naming the file."""
    r = CliRunner().invoke(app, ["bench", "engine", "--packing", str(tmp_path / "no.txt")])
    assert r.exit_code == 2
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2\n3 4\n")
    r2 = CliRunner().invoke(app, ["bench", "engine", "--packing", str(bad)])
    assert r2.exit_code == 2
    assert "bad.txt" in r2.output and len(r2.output.strip().splitlines()) == 1
