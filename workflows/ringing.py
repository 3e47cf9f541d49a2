#!/usr/bin/env python3
"""How smooth a run's stress-strain curve is before its peak: the ringing left by the loading.

Usage (from the repository root)::

    .venv/bin/python workflows/ringing.py RUN.zarr [RUN2.zarr ...] [--windows 0.6,1.0,1.6,2.0]
        [--plot curve.png] [--json]

For each window [a, b) of axial strain (in ‰; default edges 0.6, 1.0, 1.6, 2.0, 3.0) the
``history`` samples of the run before its peak stress that fall in it are fitted with a cubic
in ε, and the rms of σ minus that fit is the ringing in that window [Pa]: a smooth curve leaves
only the sampling noise, a stress wave bouncing between the platens leaves its amplitude / √2.
Prints one line per store and window (``--json``: one JSON object per store). ``--plot`` draws
each curve to its peak with the residual of the fits below it.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
DEFAULT_EDGES = (0.6, 1.0, 1.6, 2.0, 3.0)  # axial strain [‰]
MIN_SAMPLES = 8  # a cubic through fewer samples than this says nothing about the ringing


class HistoryError(Exception):
    """A store without a usable ``history`` group (one line for the user, exit code 2)."""


def read_history(store: Path) -> tuple[F64, F64]:
    """Axial strain [1] and stress [Pa] of ``store``'s ``history`` group, up to the peak."""
    import zarr

    try:
        g = zarr.open_group(store, mode="r", zarr_format=3)
        h = g["history"]
        eps = np.asarray(h["strain"][:], dtype=np.float64)
        sig = np.asarray(h["stress"][:], dtype=np.float64)
    except (FileNotFoundError, KeyError, ValueError) as err:
        raise HistoryError(
            f"ringing: {store}: not a run store with a history group ({err})"
        ) from None
    if sig.size == 0:
        raise HistoryError(f"ringing: {store}: the history is empty")
    k = int(np.argmax(sig))
    return eps[: k + 1], sig[: k + 1]


def cubic_residual(eps: F64, sig: F64) -> F64:
    """σ minus its least-squares cubic in ε [Pa] (ε centred and scaled for conditioning)."""
    x = (eps - eps.mean()) / max(float(np.ptp(eps)), 1e-300)
    coef = np.polyfit(x, sig, 3)
    return sig - np.polyval(coef, x)


def ringing(eps: F64, sig: F64, edges_permil: Sequence[float]) -> list[dict[str, Any]]:
    """Rms residual [Pa] of a cubic fit in each strain window; ``None`` where too few samples."""
    out: list[dict[str, Any]] = []
    for a, b in itertools.pairwise(edges_permil):
        m = (eps >= a * 1e-3) & (eps < b * 1e-3)
        n = int(m.sum())
        rms = (
            float(np.sqrt(np.mean(cubic_residual(eps[m], sig[m]) ** 2)))
            if n >= MIN_SAMPLES
            else None
        )
        out.append({"from_permil": a, "to_permil": b, "samples": n, "rms_Pa": rms})
    return out


def plot(curves: list[tuple[str, F64, F64]], edges: Sequence[float], path: Path) -> None:
    """Each curve to its peak (top) and the residual of the window fits (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, rx) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, height_ratios=(2, 1))
    for label, eps, sig in curves:
        (line,) = ax.plot(eps * 1e3, sig / 1e6, lw=1, label=label)
        for a, b in itertools.pairwise(edges):
            m = (eps >= a * 1e-3) & (eps < b * 1e-3)
            if int(m.sum()) >= MIN_SAMPLES:
                rx.plot(eps[m] * 1e3, cubic_residual(eps[m], sig[m]) / 1e3, lw=0.8,
                        color=line.get_color())  # fmt: skip
    for e in edges:
        rx.axvline(e, color="0.8", lw=0.5)
    ax.set_ylabel("axial stress σ [MPa]")
    ax.legend(fontsize=8)
    ax.set_title("stress-strain to the peak; below: σ minus a cubic per strain window")
    rx.set_xlabel("axial strain ε [‰]")
    rx.set_ylabel("residual [kPa]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Ringing of stress-strain curves before the peak.")
    ap.add_argument("stores", nargs="+", type=Path)
    ap.add_argument("--windows", default=",".join(str(e) for e in DEFAULT_EDGES),
                    help="window edges in axial strain [‰], comma-separated")  # fmt: skip
    ap.add_argument("--plot", type=Path, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    try:
        edges = [float(v) for v in args.windows.split(",")]
    except ValueError:
        print(f"ringing: --windows: not a list of numbers: {args.windows!r}", file=sys.stderr)
        return 2
    if len(edges) < 2 or any(b <= a for a, b in itertools.pairwise(edges)):
        print("ringing: --windows: need at least two increasing edges", file=sys.stderr)
        return 2
    curves = []
    for store in args.stores:
        try:
            eps, sig = read_history(store)
        except HistoryError as err:
            print(err, file=sys.stderr)
            return 2
        res = ringing(eps, sig, edges)
        curves.append((store.parent.name + "/" + store.name, eps, sig))
        if args.json:
            print(json.dumps({"store": str(store), "peak_stress_Pa": float(sig[-1]),
                              "peak_strain": float(eps[-1]), "windows": res}))  # fmt: skip
        else:
            for w in res:
                rms = "n/a" if w["rms_Pa"] is None else f"{w['rms_Pa'] / 1e3:.2f} kPa"
                print(f"{store}: ε {w['from_permil']}–{w['to_permil']} ‰: rms {rms} "
                      f"({w['samples']} samples)")  # fmt: skip
    if args.plot is not None:
        plot(curves, edges, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
