"""Provenance for the root attrs: package versions and the git revision of the source."""

from __future__ import annotations

import json
import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

PACKAGES = ("mcsflow", "numpy", "numba", "zarr", "xarray", "dask", "scipy", "pydantic")


def package_versions() -> str:
    """JSON text ``{"python": ..., "numpy": ..., ...}`` of the packages that shape the results."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return json.dumps(out, sort_keys=True)


def git_revision() -> str:
    """``git rev-parse HEAD`` of the mcsflow source (``-dirty`` if modified), else ``unknown``."""
    src = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(
            ["git", "-C", str(src), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{rev}-dirty" if dirty else (rev or "unknown")
