"""Export the study JSON Schema to ``data_schemas/config.schema.json``.

``python -m mcsflow.config.schema --write`` regenerates it; ``--check`` exits 1 when the committed
file is stale (a test runs the same comparison).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from mcsflow.config.study import Study

SCHEMA_NAME = "config.schema.json"


def config_schema() -> dict[str, object]:
    """The JSON Schema of a study file (draft 2020-12, from the pydantic models)."""
    schema = Study.model_json_schema(mode="validation")
    schema["properties"].pop("base_dir", None)  # set by the loader, not by the file
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = "mcsflow/config.schema.json"
    return schema


def render() -> str:
    """The schema as stable, pretty JSON text."""
    return json.dumps(config_schema(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    """CLI: ``--write`` or ``--check`` against ``data_schemas/config.schema.json``."""
    from mcsflow.registry import schema_dir

    args = sys.argv[1:] if argv is None else argv
    path = Path(schema_dir()) / SCHEMA_NAME
    if "--write" in args:
        path.write_text(render(), encoding="utf-8")
        print(f"wrote {path}")
        return 0
    if path.is_file() and path.read_text(encoding="utf-8") == render():
        print(f"{path} is up to date")
        return 0
    print(f"{path} is stale: run python -m mcsflow.config.schema --write")
    return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
