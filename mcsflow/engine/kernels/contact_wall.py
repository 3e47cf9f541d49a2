"""Disc-wall geometry: nearest point of a segment; the wall contact uses the linear law."""

from numba import njit


@njit(cache=True, inline="always")
def closest_on_segment(px: float, py: float, x0: float, y0: float, x1: float, y1: float):
    """Nearest point (qx, qy) [m] of the segment (x0, y0)-(x1, y1) to the point (px, py)."""
    ex = x1 - x0
    ey = y1 - y0
    ll = ex * ex + ey * ey
    s = ((px - x0) * ex + (py - y0) * ey) / ll
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    return x0 + s * ex, y0 + s * ey
