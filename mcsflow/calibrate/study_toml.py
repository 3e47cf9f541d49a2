"""Write a :class:`~mcsflow.config.study.Study` back to a TOML study file.

The file holds every resolved key (``None`` values, the study's defaults for "not set", are
left out), so ``mcsflow run`` reads it back into the same study. Relative paths of the study
(``sand.psd``, ``materials.table``) are written absolute when they are not ``"default"``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from mcsflow.config.study import Study, load_study

PATH_KEYS = (("sand", "psd"), ("materials", "table"))


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write {v} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _table(name: str, data: dict[str, Any], lines: list[str]) -> None:
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict) and v is not None}
    subs = {k: v for k, v in data.items() if isinstance(v, dict)}
    if scalars or not subs:
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {_value(v)}" for k, v in scalars.items())
        lines.append("")
    for k, v in subs.items():
        if any(x is not None for x in v.values()):
            _table(f"{name}.{k}", v, lines)


def study_to_toml(study: Study, header: str = "") -> str:
    """TOML text of the full study (``header`` lines become ``#`` comments on top)."""
    data = study.model_dump(mode="json")
    data.pop("base_dir", None)
    for section, key in PATH_KEYS:
        value = data.get(section, {}).get(key)
        if isinstance(value, str) and value != "default":
            data[section][key] = str(study.resolve_path(value).resolve())
    lines = [f"# {ln}".rstrip() for ln in header.splitlines()]
    if lines:
        lines.append("")
    for name, section in data.items():
        _table(name, section, lines)
    return "\n".join(lines).rstrip() + "\n"


def write_study(study: Study, path: Path, header: str = "") -> Path:
    """Write the study to ``path`` and check that it loads back to the same study."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(study_to_toml(study, header), encoding="utf-8")
    back = load_study(tmp)
    mine = study.model_dump(mode="json") | {"base_dir": ""}
    theirs = back.model_dump(mode="json") | {"base_dir": ""}
    for section, key in PATH_KEYS:
        for d, s in ((mine, study), (theirs, back)):
            v = d[section][key]
            if isinstance(v, str) and v != "default":
                d[section][key] = str(s.resolve_path(v).resolve())
    if mine != theirs:  # pragma: no cover - a writer bug, not a user error
        tmp.unlink()
        raise RuntimeError(f"{path}: the written study does not read back the same")
    tmp.replace(path)
    return path
