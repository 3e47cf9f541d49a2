#!/usr/bin/env python3
"""The scale study: how time, memory and the results move with the specimen size.

Usage (from the repository root), after one ``paper_scale.py`` run per scale::

    .venv/bin/python workflows/paper_scale.py --scale 0.1 \
        --results workflows/results/typical_conditions_s0.1
    .venv/bin/python workflows/paper_scale.py                 # scale 1: workflows/results
    .venv/bin/python workflows/scale_study.py workflows/results/typical_conditions_s0.1 \
        workflows/results --out workflows/results

Reads each folder's ``typical_conditions_summary.json`` and writes
``typical_conditions_scale_study.md`` (a table: per-stage wall time and peak memory, store
size, σ_p, E, ε_p and the Mw statistics per scale, beside the paper), the same numbers as
``typical_conditions_scale_study.json`` and the figure ``typical_conditions_scale_study.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

STAGES = ("generate", "run", "analyse", "report")


def _row(summary: dict[str, Any]) -> dict[str, Any]:
    p, t, m = summary["pipeline"], summary["table3"], summary.get("mw") or {}
    gen, run = p.get("generate") or {}, p.get("run") or {}
    return {
        "scale": p["scale"],
        "study": p["study"],
        "calibrated": p["calibrated"],
        "discs": (gen.get("sand_discs") or 0) + (gen.get("calcite_seeds") or 0),
        "steps": run.get("steps"),
        "cracks": run.get("cracks"),
        "timings": summary["timings"],
        "peak_memory_GiB_by_stage": summary["peak_memory_GiB_by_stage"],
        "store_MiB": p["store_MiB"],
        "load_average": p["load_average"],
        "peak_stress": t.get("peak_stress"),
        "modulus_secant": t.get("modulus_secant"),
        "peak_strain": t.get("peak_strain"),
        "events": m.get("n"),
        "mw_min": m.get("mw_min"),
        "mw_max": m.get("mw_max"),
        "mu": m.get("mu"),
        "sigma": m.get("sigma"),
        "gauss_r2": m.get("r2"),
        "mode": [m.get("mode_low"), m.get("mode_high")],
        "eq22_r2": (summary.get("crack_growth") or {}).get("r2"),
        "finished_utc": p.get("finished_utc"),
    }


def _f(v: Any, scale: float = 1.0, fmt: str = ".3g") -> str:
    return "n/a" if not isinstance(v, int | float) else format(v * scale, fmt)


def markdown(rows: list[dict[str, Any]], machine: dict[str, Any]) -> str:
    """The scale-study page."""
    studies = sorted({r["study"] for r in rows})
    cal = all(r["calibrated"] for r in rows)
    out = [
        "# The scale study (typical conditions)",
        "",
        f"Study {', '.join(f'`{s}`' for s in studies)} "
        f"({'calibrated' if cal else '**uncalibrated**: Table 2 as printed'}), one specimen "
        "(seed 20260101) per scale, made by `workflows/paper_scale.py --scale S` and collected by "
        "`workflows/scale_study.py`. Machine: "
        f"{machine.get('cpu')}, {machine.get('cores')} cores; **shared and busy** (load averages "
        "below): the wall times are what this machine gave under that load, not a benchmark.",
        "",
        "## Time and memory per stage",
        "",
        "| scale | discs | steps | generate | run | analyse | report | total | peak memory "
        "(gen / run / analyse / report) | store | load (run start → end) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        t, mem = r["timings"], r["peak_memory_GiB_by_stage"]
        la = r["load_average"]["run"]
        load = ", ".join(f"{a:.0f} → {b:.0f}" for a, b in zip(la["start"], la["end"], strict=False))
        out.append(
            f"| {r['scale']:g} | {r['discs']:,} | {r['steps']:,} | "
            + " | ".join(f"{t[s]:.0f} s" for s in (*STAGES, "total"))
            + " | "
            + " / ".join(f"{mem[s]:.2f}" for s in STAGES)
            + f" GiB | {r['store_MiB']:.0f} MiB | {load} |"
        )
    out += [
        "",
        "## Results against size",
        "",
        "| scale | σ_p [MPa] | E secant [GPa] | ε_p [‰] | cracks | events | Mw range | "
        "Gaussian μ, σ (R²) | most likely bin | eq 22 R² |",
        "|---|---|---|---|---|---|---|---|---|---|",
        "| paper | 4.80 | 1.42 | 3.4 | - | - | −7.6 … −6.1 | - | −6.8 … −6.6 | 0.992 |",
    ]
    for r in rows:
        out.append(
            f"| {r['scale']:g} | {_f(r['peak_stress'], 1e-6)} | {_f(r['modulus_secant'], 1e-9)} "
            f"| {_f(r['peak_strain'], 1e3)} | {r['cracks']} | {r['events']} | "
            f"{_f(r['mw_min'], 1, '.2f')} … {_f(r['mw_max'], 1, '.2f')} | "
            f"{_f(r['mu'], 1, '.2f')}, {_f(r['sigma'], 1, '.2f')} ({_f(r['gauss_r2'], 1, '.3f')})"
            f" | {_f(r['mode'][0], 1, '.1f')} … {_f(r['mode'][1], 1, '.1f')} | "
            f"{_f(r['eq22_r2'], 1, '.3f')} |"
        )
    out += [
        "",
        "![results and stage times against scale](typical_conditions_scale_study.png)",
        "",
        "One specimen per scale: differences of a few per cent in σ_p and ε_p are within the "
        "realisation noise of a single specimen (`docs/run.md`).",
        "",
    ]
    return "\n".join(out)


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    """σ_p, E, ε_p and Mw μ against scale (paper lines), and stage wall times."""
    from mcsflow.plotting import new_figure, save

    fig = new_figure(11.0, 6.5)
    ax = fig.subplots(2, 3).ravel()
    sc = [r["scale"] for r in rows]
    for a, key, k, label, paper in (
        (ax[0], "peak_stress", 1e-6, "σ_p [MPa]", 4.80),
        (ax[1], "modulus_secant", 1e-9, "E secant [GPa]", 1.42),
        (ax[2], "peak_strain", 1e3, "ε_p [‰]", 3.4),
        (ax[3], "mu", 1.0, "Gaussian μ of Mw", -6.7),
    ):
        a.plot(sc, [r[key] * k if r[key] is not None else float("nan") for r in rows], "o-")
        a.axhline(paper, color="grey", ls=":", label="paper")
        a.set_xlabel("scale")
        a.set_ylabel(label)
        a.legend(fontsize=8)
    for s in (*STAGES, "total"):
        ax[4].plot(sc, [r["timings"][s] for r in rows], "o-", label=s)
    ax[4].set_yscale("log")
    ax[4].set_xlabel("scale")
    ax[4].set_ylabel("wall time [s] (busy machine)")
    ax[4].legend(fontsize=7)
    for s in STAGES:
        ax[5].plot(sc, [r["peak_memory_GiB_by_stage"][s] for r in rows], "o-", label=s)
    ax[5].set_xlabel("scale")
    ax[5].set_ylabel("peak memory [GiB]")
    ax[5].legend(fontsize=7)
    save(fig, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="scale_study.py", description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, nargs="+", help="paper_scale.py --results folders")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    summaries = []
    for d in a.runs:
        f = d / "typical_conditions_summary.json"
        if not f.is_file():
            print(f"scale_study.py: {f}: no such file", file=sys.stderr)
            return 2
        summaries.append(json.loads(f.read_text(encoding="utf-8")))
    rows = sorted((_row(s) for s in summaries), key=lambda r: r["scale"])
    a.out.mkdir(parents=True, exist_ok=True)
    stem = a.out / "typical_conditions_scale_study"
    doc = {"machine": summaries[0].get("machine", {}), "rows": rows}
    stem.with_suffix(".json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    stem.with_suffix(".md").write_text(markdown(rows, doc["machine"]), encoding="utf-8")
    plot(rows, stem.with_suffix(".png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
