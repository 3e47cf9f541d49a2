"""Base class for configuration sections: frozen, strict, units in field descriptions."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class Section(BaseModel):
    """A frozen, validated configuration section.

    Unknown keys are rejected (``extra="forbid"``); every field states its unit in its
    description so that ``mcsflow check`` and the JSON Schema show them.
    """

    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
        validate_default=True,
        str_strip_whitespace=True,
        use_attribute_docstrings=False,
    )
