"""Configuration of the run store (Zarr v3): sampling, chunking, checkpoints, AE taps."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mcsflow.config.base import Section


class OutputConfig(Section):
    """What the run writes and how often."""

    # one Field per key, declared as in every section (config/ae.py): alike in shape only
    history_every: int = Field(50, ge=1, description="steps between history rows [1]")
    checkpoint_every: int = Field(
        20_000, ge=1, description="steps between checkpoints (engine state + writer marks) [1]"
    )
    chunk_rows: int = Field(
        65_536, ge=16, description="rows per chunk of the appendable groups [1]"
    )
    live_flush_seconds: float = Field(
        5.0,
        ge=0.0,
        description="wall time between partial flushes of history for live readers [s] "
        "(0: after every sample)",
    )
    ae_window_max: int = Field(
        0,
        ge=0,
        description="W_max: steps after each crack for which the contact forces of its source "
        "bodies are recorded; upper bound of any AE window; 0: ae.window_max_factor times the "
        "longest crack window of the [ae] rule [1]",
    )
    ae_taps: Literal["event", "window_max"] = Field(
        "event",
        description="how long the source bodies of a crack are tapped: 'event' while the "
        "crack's event (grouped by the [ae] rule) needs them, up to ae_tap_margin crack windows "
        "after each of its cracks; 'window_max' W_max steps after each crack (covers any "
        "re-clustering of the cracks)",
    )
    ae_tap_margin: float = Field(
        3.0,
        ge=1.0,
        description="ae_taps = 'event': a group's bodies are tapped until max over its cracks "
        "of step + ae_tap_margin x the crack's window (room for windows extended to hold "
        "their peak) [1]",
    )
