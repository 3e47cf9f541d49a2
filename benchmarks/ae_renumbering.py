"""Renumber the discs of a run store and check that the AE catalog does not change.

The permutation is applied to the store's data (the dynamics cannot be re-run with another
numbering and stay bit-identical: the summation order of the contact forces would change):

* disc ids: a random permutation of 0..n_disc-1 applied to ``cracks.disc_i/disc_j`` and
  ``ae_taps.source/other`` (walls, -1 - wall, unchanged);
* body ids: free discs follow their disc; crystal bodies (n_disc + clump) get a random
  permutation of the clump ids;
* each crack's two discs (and bodies, radii) swapped with probability 1/2;
* cracks of one step put in a random order (a renumbering of the bonds), ``ae_taps.crack``
  and ``tap_start`` remapped, and the rows of each crack shuffled;
* body-tap rows (layout 3): bodies renumbered, the rows of each step shuffled
  (:func:`mcsflow.ae.synthetic.renumber_store`).

Both stores are analysed in-process with the store's own ``[ae]`` rules; every catalog variable
is compared (crack indices mapped back), floats to ``--rtol`` (default 1e-12) relative.
Usage: ``python benchmarks/ae_renumbering.py RUN.zarr OUT.zarr [--seed 1]``; prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mcsflow.ae.run import analyse_run
from mcsflow.ae.store import open_group
from mcsflow.ae.synthetic import renumber_store


def renumber(src: Path, dst: Path, seed: int) -> np.ndarray:
    """Write the renumbered copy; returns new crack row -> old crack row."""
    spec = open_group(src, "specimen")
    n_disc = int(spec.sizes["disc"])
    n_clump = int(spec["clump"].values.max()) + 1
    return renumber_store(src, dst, seed, n_disc, n_clump)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("run", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rtol", type=float, default=1e-12)
    args = ap.parse_args()
    order = renumber(args.run, args.out, args.seed)
    a = analyse_run(args.run, workers=0, write=False)
    b = analyse_run(args.out, workers=0, write=False)
    worst: dict[str, float] = {}
    bad: list[str] = []
    for k in a.data_vars:
        x, y = a[k].values, b[k].values
        if k in ("first_crack", "last_crack", "member_crack"):
            y = order[y]
            if k == "member_crack":  # compare each event's member set
                x = np.concatenate(
                    [np.sort(x[s : s + c]) for s, c in zip(a.member_start.values,
                                                          a.member_count.values, strict=True)]
                )  # fmt: skip
                y = np.concatenate(
                    [np.sort(y[s : s + c]) for s, c in zip(b.member_start.values,
                                                          b.member_count.values, strict=True)]
                )  # fmt: skip
        if x.shape != y.shape:
            bad.append(f"{k}: shape {x.shape} vs {y.shape}")
            continue
        if np.issubdtype(x.dtype, np.floating):
            fin = np.isfinite(x) | np.isfinite(y)
            rel = np.abs(x - y)[fin] / np.maximum(np.abs(x)[fin], 1e-300)
            worst[k] = float(rel.max(initial=0.0))
            same_nan = np.array_equal(np.isnan(x), np.isnan(y))
            if worst[k] > args.rtol and not np.allclose(x[fin], y[fin], rtol=args.rtol, atol=0):
                bad.append(f"{k}: max rel diff {worst[k]:.3g}")
            if not same_nan:
                bad.append(f"{k}: NaN pattern differs")
        elif not np.array_equal(x, y):
            bad.append(f"{k}: {int(np.sum(x != y))} rows differ")
    print(
        json.dumps(
            {
                "events": int(a.sizes["event"]),
                "cracks": int(a.attrs["n_cracks_used"]),
                "identical_within_rtol": not bad,
                "problems": bad,
                "max_rel_diff": {k: v for k, v in worst.items() if v > 0.0},
            }
        )
    )


if __name__ == "__main__":
    main()
