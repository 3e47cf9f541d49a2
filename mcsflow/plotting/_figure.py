"""Figure helpers: plain :class:`matplotlib.figure.Figure` objects (no pyplot, no GUI backend).

A ``Figure`` made directly renders with the Agg canvas on ``savefig``, so nothing here depends
on a display or on the global pyplot state.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

DPI = 120


def new_figure(width: float = 6.4, height: float = 4.8) -> Figure:
    """A new figure of ``width`` x ``height`` inches with constrained layout."""
    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG to ``path`` (parent folders created); returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, format="png", dpi=DPI)
    return p
