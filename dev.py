#!/usr/bin/env python3
"""Developer entry point: needs only Python 3.11+ (with venv and pip) on a fresh machine.

    python3 dev.py demo    # create/refresh .venv, run the main job at a small default scale
    python3 dev.py test    # create/refresh .venv (with test + viz extras), lint, run the tests
                           # (two pytest-xdist workers; extra arguments go to pytest)
    python3 dev.py lock    # regenerate constraints.txt from the current .venv

Both setup commands install with the committed ``constraints.txt`` so every machine (and CI) gets
the same versions. The venv is refreshed when pyproject.toml or constraints.txt change.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = Path(os.environ.get("MCSFLOW_VENV", ROOT / ".venv"))
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / "python"
EXTRAS = "viz,dev"
DEMO_OUT = ROOT / "demo-out"


def _say(msg: str) -> None:
    print(f"[dev.py] {msg}", flush=True)


def _run(*cmd: str | Path, check: bool = True, env: dict[str, str] | None = None) -> int:
    _say(" ".join(str(c) for c in cmd))
    return subprocess.run([str(c) for c in cmd], cwd=ROOT, check=check, env=env).returncode


def _fingerprint() -> str:
    h = hashlib.sha256()
    for name in ("pyproject.toml", "constraints.txt"):
        p = ROOT / name
        if p.is_file():
            h.update(p.read_bytes())
    h.update(EXTRAS.encode())
    return h.hexdigest()


def ensure_venv() -> None:
    """Create .venv if needed and install mcsflow (editable) with the pinned constraints."""
    stamp = VENV / ".mcsflow-installed"
    if stamp.is_file() and stamp.read_text() == _fingerprint() and PY.exists():
        return
    if not PY.exists():
        _say(f"creating virtual environment {VENV}")
        venv.EnvBuilder(with_pip=True, clear=False).create(VENV)
    pip = [PY, "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    cons = ROOT / "constraints.txt"
    cargs = ["-c", cons] if cons.is_file() else []
    _run(*pip, *cargs, "-e", f".[{EXTRAS}]")
    stamp.write_text(_fingerprint())


def demo() -> int:
    """The main job at a small default scale (the paper's typical conditions, scale 0.1)."""
    ensure_venv()
    mcs = BIN / "mcsflow"
    study = ROOT / "workflows" / "typical_conditions.toml"
    DEMO_OUT.mkdir(exist_ok=True)
    run = DEMO_OUT / "run.zarr"
    _run(mcs, "composition")
    _run(mcs, "check", study, "--scale", "0.1")
    _run(mcs, "run", study, "--out", run, "--scale", "0.1", "--overwrite")
    _run(mcs, "analyse", run)
    _run(mcs, "report", run, "--out", DEMO_OUT / "report")
    _say(f"done: run store {run}, figures and summary.json in {DEMO_OUT / 'report'}")
    return 0


TEST_WORKERS = 2
"""pytest-xdist workers of ``dev.py test`` (pass ``-n 0`` for one process)."""


def test() -> int:
    """Lint, format check and the default test suite; 'no tests ran' (exit 5) is a failure."""
    ensure_venv()
    env = dict(os.environ)
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".venv" / "numba-cache"))
    _run(BIN / "ruff", "check", ".")
    _run(BIN / "ruff", "format", "--check", ".")
    args = sys.argv[2:]
    if not any(a == "-n" or a.startswith(("-n", "--numprocesses", "-pno:xdist")) for a in args):
        # two pytest-xdist workers, one per core of the CI machine; the tests that share the
        # session's real runs or the synthetic report run in one worker each (tests/conftest.py)
        args = ["-n", str(TEST_WORKERS), "--dist", "loadgroup", *args]
    rc = _run(PY, "-m", "pytest", *args, check=False, env=env)
    if rc == 5:
        _say("pytest collected no tests: that is a failure")
        return 1
    return rc


def lock() -> int:
    """Regenerate constraints.txt from the installed venv (pip freeze, without mcsflow itself)."""
    out = subprocess.run(
        [str(PY), "-m", "pip", "freeze", "--exclude-editable"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    lines = [ln for ln in out.splitlines() if ln and not ln.lower().startswith("mcsflow")]
    (ROOT / "constraints.txt").write_text(
        "# pinned versions for dev.py and CI; regenerate with: python3 dev.py lock\n"
        + "\n".join(lines)
        + "\n"
    )
    _say(f"wrote constraints.txt ({len(lines)} packages)")
    return 0


def main() -> int:
    cmds = {"demo": demo, "test": test, "lock": lock}
    if len(sys.argv) < 2 or sys.argv[1] not in cmds:
        print(__doc__)
        return 2
    try:
        return cmds[sys.argv[1]]()
    except subprocess.CalledProcessError as err:
        _say(f"failed with exit code {err.returncode}")
        return err.returncode or 1


if __name__ == "__main__":
    raise SystemExit(main())
