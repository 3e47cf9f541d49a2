"""Deterministic row generators for the store tests (no engine: plain dicts of arrays)."""

from __future__ import annotations

import json

import numpy as np

from mcsflow.registry import group_specs

CONFIG_JSON = json.dumps({"study": {"name": "store test", "seed": 7}})


def rows(group: str, start: int, n: int) -> dict[str, np.ndarray]:
    """Rows ``start .. start+n`` of ``group``: each value is a function of its row index.

    Integers are ``row * (col + 1)``, floats ``row + col / 8`` so every row is distinct and a
    lost, duplicated or shifted row changes the values.
    """
    idx = np.arange(start, start + n, dtype=np.int64)
    out: dict[str, np.ndarray] = {}
    for col, (name, spec) in enumerate(group_specs(group).items()):
        dt = np.dtype(spec.dtype)
        if dt.kind == "f":
            out[name] = (idx + col / 8.0).astype(dt)
        else:
            out[name] = ((idx * (col + 1)) % np.iinfo(dt).max).astype(dt)
    return out


def random_rows(group: str, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """``n`` random rows of ``group`` (seeded generator)."""
    out: dict[str, np.ndarray] = {}
    for name, spec in group_specs(group).items():
        dt = np.dtype(spec.dtype)
        if dt.kind == "f":
            out[name] = rng.normal(size=n).astype(dt)
        else:
            out[name] = rng.integers(-100, 100, size=n).astype(dt)
    return out


def concat(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Concatenate row dicts."""
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
