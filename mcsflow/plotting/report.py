"""Write the figures and ``summary.json`` of a :class:`~mcsflow.analysis.RunAnalysis`.

Files in the report folder: ``stress_strain.png`` (Fig 5), ``crack_growth.png`` (eq 22),
``force_chains_<P>.png`` per monitoring point with a snapshot (Fig 6), and with AE events
``mw_histogram.png`` (Fig 8), ``gutenberg_richter.png`` and ``mw_cloud_<P>.png`` per point
with events (Fig 7); ``summary.json`` holds every number (see ``docs/analysis.md``);
``report.md`` shows every figure beside its numbers and the paper's
(:mod:`mcsflow.plotting.report_markdown`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mcsflow.analysis.run_analysis import RunAnalysis
from mcsflow.plotting._figure import save
from mcsflow.plotting.cloud_maps import plot_cloud_map
from mcsflow.plotting.crack_growth import plot_crack_growth
from mcsflow.plotting.force_chains import plot_force_chains
from mcsflow.plotting.magnitude import plot_gutenberg_richter, plot_mw_histogram
from mcsflow.plotting.report_markdown import report_markdown
from mcsflow.plotting.stress_strain import plot_stress_strain


def render_figures(res: RunAnalysis, out_dir: str | Path) -> list[Path]:
    """Render every figure the analysis supports into ``out_dir``; returns the PNG paths."""
    out = Path(out_dir)
    files = [
        save(plot_stress_strain(res.history, res.points, res.macro), out / "stress_strain.png"),
        save(
            plot_crack_growth(res.growth_step, res.growth_cracks, res.growth),
            out / "crack_growth.png",
        ),
    ]
    fmax = max((float(s.force.max()) for s in res.segments.values() if s.force.size), default=0)
    steps = {p.name: p.step for p in res.points}
    for name, seg in res.segments.items():
        fig = plot_force_chains(seg, fmax=fmax or None, cracks_xy=res.cracks_until(steps[name]))
        files.append(save(fig, out / f"force_chains_{name}.png"))
    if res.histogram is not None and res.histogram.n:
        files.append(save(plot_mw_histogram(res.histogram), out / "mw_histogram.png"))
    gr, hist = res.gutenberg_richter, res.histogram
    if gr is not None and res.events is not None and hist is not None and hist.n:
        fig = plot_gutenberg_richter(res.events["mw"].values, gr)
        files.append(save(fig, out / "gutenberg_richter.png"))
    if res.maps is not None:
        vals = res.maps["mw_map"].values
        finite = vals[np.isfinite(vals)]
        clim = (float(finite.min()), float(finite.max())) if finite.size else None
        if clim is not None and clim[1] <= clim[0]:
            clim = (clim[0] - 0.1, clim[1] + 0.1)
        for k, name in enumerate(res.maps.attrs["points"].split()):
            if int(res.maps["map_events"].values[k]) == 0:
                continue
            start = res.events["start_step"].values if res.events is not None else None
            ev = res.events.isel(event=start <= steps[name]) if start is not None else None
            fig = plot_cloud_map(res.maps, name, events=ev, clim=clim)
            files.append(save(fig, out / f"mw_cloud_{name}.png"))
    return files


def write_report(
    res: RunAnalysis, out_dir: str | Path, *, run_info: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Figures, ``summary.json`` and ``report.md`` in ``out_dir``; returns the summary.

    ``run_info`` ({label: value}, e.g. study name, scale, seed) heads ``report.md``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = render_figures(res, out)
    summary = res.summary()
    summary["report_dir"] = str(out)
    summary["figures"] = [f.name for f in files]
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", "utf-8")
    title = f"Report: {res.path.name}"
    text = report_markdown(summary, figure_dir=".", title=title, run_info=run_info)
    (out / "report.md").write_text(text, "utf-8")
    return summary
