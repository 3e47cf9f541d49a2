"""Import rules of the architecture (docs/architecture.md), enforced by parsing every module."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "mcsflow"

# layer -> mcsflow layers it must never import (prefix match on dotted names)
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "engine": ("io", "ae", "analysis", "plotting", "specimen", "loading", "calibrate"),
    "specimen": ("io", "ae", "analysis", "loading", "plotting", "calibrate"),
    "loading": ("io", "ae", "analysis", "specimen", "plotting", "calibrate"),
    "io": ("engine", "specimen", "loading", "ae", "analysis", "plotting", "calibrate"),
    "ae": ("engine", "specimen", "loading", "plotting", "calibrate"),
    "analysis": ("engine", "specimen", "loading", "calibrate"),
    "plotting": ("engine", "specimen", "loading"),
    "config": ("engine", "specimen", "loading", "io", "ae", "analysis", "plotting"),
}
NOBODY_IMPORTS = ("cli", "commands")
KERNEL_ALLOWED = {"numpy", "numba", "math", "__future__", "typing", "collections"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, mod: str | None = None) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    mod = mod or _module_name(path)
    package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    found: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            found.append(name)
            found.extend(f"{name}.{a.name}" for a in node.names)
    return found


def _modules() -> list[Path]:
    return sorted(PKG.rglob("*.py"))


def test_there_are_modules_to_check() -> None:
    assert len(_modules()) > 10


def violations(mod: str, imports: list[str]) -> list[str]:
    """Broken import rules of module ``mod`` (dotted name) given its imported names."""
    parts = mod.split(".")
    layer = parts[1] if len(parts) > 1 else ""
    own = [i for i in imports if i == "mcsflow" or i.startswith("mcsflow.")]
    out: list[str] = []
    if parts[1:3] == ["engine", "kernels"]:
        out += [i for i in imports if i.split(".")[0] not in KERNEL_ALLOWED | {"mcsflow"}]
        out += [i for i in own if not i.startswith("mcsflow.engine.kernels")]
    for target in own:
        tparts = target.split(".")
        if len(tparts) < 2:
            continue
        tlayer = tparts[1]
        into_cli = layer not in NOBODY_IMPORTS and tlayer in NOBODY_IMPORTS
        if into_cli or tlayer in FORBIDDEN.get(layer, ()):
            out.append(target)
    return out


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG.parent)))
def test_import_rules(path: Path) -> None:
    mod = _module_name(path)
    bad = violations(mod, _imports(path))
    assert not bad, f"{mod} breaks the import rules of docs/architecture.md: {bad}"


def test_rule_checker_catches_violations(tmp_path: Path) -> None:
    """The checker resolves relative imports and flags forbidden ones (the rule can fail)."""
    probe = tmp_path / "probe.py"
    probe.write_text("from ..engine import kernels\nimport mcsflow.cli\nimport numpy\n")
    names = _imports(probe, "mcsflow.ae.probe")
    assert "mcsflow.engine" in names
    assert violations("mcsflow.ae.probe", names) == [
        "mcsflow.engine",
        "mcsflow.engine.kernels",
        "mcsflow.cli",
    ]
    assert violations("mcsflow.engine.kernels.bond", ["scipy.spatial"]) == ["scipy.spatial"]
    assert violations("mcsflow.engine.kernels.bond", ["mcsflow.materials"]) == ["mcsflow.materials"]
    assert violations("mcsflow.io.store", ["mcsflow.registry", "xarray"]) == []
