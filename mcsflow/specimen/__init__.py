"""Specimen genesis (paper section 2): sand PSD, irregular calcite crystals, packing, bonds.

Public API (see ``docs/specimen.md``): :func:`build_specimen` (study → :class:`Specimen`),
:func:`load_specimen` (store → Specimen), ``Specimen.to_dataset()`` (the ``specimen`` group),
:func:`to_engine_state` and :func:`build_simulation` (Specimen → engine). Never imports
``mcsflow.io``.
"""

from mcsflow.specimen.build import (
    Specimen,
    build_simulation,
    build_specimen,
    load_specimen,
    to_engine_state,
)

__all__ = ["Specimen", "build_simulation", "build_specimen", "load_specimen", "to_engine_state"]
