"""Helpers that build tiny run stores with known answers (layout of docs/store-layout.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mcsflow.ae.synthetic import Contact, StoreBuilder


def contact(
    source: int,
    other: int,
    point: tuple[float, float],
    exerted_change: tuple[float, float],
    w: int,
    *,
    ref: tuple[float, float] = (0.0, 0.0),
    ramp: bool = False,
) -> Contact:
    """A contact whose force the source exerts changes by ``exerted_change`` after the break.

    The stored force is the force *on* the source: ref - change (constant from offset 0, or a
    linear ramp reaching the full change at offset ``w``).
    """
    frac = np.arange(w + 1) / w if ramp else np.ones(w + 1)
    force = np.empty((w + 1, 2))
    force[:, 0] = ref[0] - exerted_change[0] * frac
    force[:, 1] = ref[1] - exerted_change[1] * frac
    pts = np.tile(np.asarray(point, dtype=float), (w + 1, 1))
    return Contact(source, other, ref, force, pts)


def four_contacts(
    src: int, a: float, f: float, kind: str, w: int, ramp: bool = False
) -> list[Contact]:
    """Four contacts at (±a, 0), (0, ±a) of one source disc with a known tensor.

    ``shear``: M = [[0, 2fa], [2fa, 0]] (double couple, eigenvalues ±2fa);
    ``open``: M = 2fa I (isotropic, positive trace); ``close``: M = -2fa I;
    ``uniaxial``: M = diag(2fa, 0) (the two x contacts push out, the y contacts do not change).
    """
    if kind == "shear":
        changes = [(0.0, f), (0.0, -f), (f, 0.0), (-f, 0.0)]
    elif kind == "uniaxial":
        changes = [(f, 0.0), (-f, 0.0), (0.0, 0.0), (0.0, 0.0)]
    elif kind == "open":
        changes = [(f, 0.0), (-f, 0.0), (0.0, f), (0.0, -f)]
    elif kind == "close":
        changes = [(-f, 0.0), (f, 0.0), (0.0, -f), (0.0, f)]
    else:
        raise ValueError(kind)
    pts = [(a, 0.0), (-a, 0.0), (0.0, a), (0.0, -a)]
    refs = [(120.0, -40.0), (-80.0, 15.0), (33.0, 300.0), (-7.0, -250.0)]  # must cancel in ΔF
    return [
        contact(src, 100 + k, p, ch, w, ref=r, ramp=ramp)
        for k, (p, ch, r) in enumerate(zip(pts, changes, refs, strict=True))
    ]


def single_crack_store(
    path: Path, kind: str, *, w: int = 20, a: float = 1e-4, f: float = 250.0, ramp: bool = False
) -> float:
    """One crack between discs 1 and 2 at the origin with the four-contact tensor; returns 2fa."""
    b = StoreBuilder(window_max=w, timestep=1e-8)
    cs = four_contacts(1, a, f, kind, w, ramp)
    # the broken bond's own contact, seen from both discs (R = 0 here: no moment)
    cs.append(contact(1, 2, (0.0, 0.0), (-400.0, 0.0), w, ref=(400.0, 0.0)))
    cs.append(contact(2, 1, (0.0, 0.0), (400.0, 0.0), w, ref=(-400.0, 0.0)))
    b.add_crack(1000, 0.0, 0.0, 1, 2, cs, mode=1 if kind != "shear" else 2)
    b.write(path, ae={"window": "steps", "window_steps": w, "cluster": "shared_disc"})
    return 2.0 * f * a
