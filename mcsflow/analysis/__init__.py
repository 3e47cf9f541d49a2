"""Section 4 of the paper on finished run stores (reads stores only; never the engine).

- :func:`table3` / :func:`macro_parameters`: peak stress, peak strain, moduli (Table 3);
- :func:`fit_growth` / :func:`growth_law`: eq 22 in the identifiable form y = a + B exp(x/d);
- :func:`mw_histogram`, :func:`b_value`: Mw statistics (Fig 8), Gutenberg-Richter b;
- :func:`cloud_maps`: Mw cloud maps at the monitoring points (Fig 7);
- :func:`force_segments`, :func:`force_stats`: force chains (Fig 6);
- :func:`analyse_store`, :func:`analysis_dataset`, :func:`write_analysis`: all of it on a store.
"""

from mcsflow.analysis.cloud_maps import cloud_maps, interpolate_mw, specimen_extent
from mcsflow.analysis.crack_growth import GrowthFit, fit_growth, growth_law
from mcsflow.analysis.force_chains import ForceSegments, ForceStats, force_segments, force_stats
from mcsflow.analysis.macro import MacroParameters, macro_parameters, table3
from mcsflow.analysis.magnitude_stats import GutenbergRichter, MwHistogram, b_value, mw_histogram
from mcsflow.analysis.points import MonitoringPoint, monitoring_points
from mcsflow.analysis.run_analysis import (
    RunAnalysis,
    analyse_store,
    analysis_dataset,
    open_finished_run,
    write_analysis,
)

__all__ = [
    "ForceSegments",
    "ForceStats",
    "GrowthFit",
    "GutenbergRichter",
    "MacroParameters",
    "MonitoringPoint",
    "MwHistogram",
    "RunAnalysis",
    "analyse_store",
    "analysis_dataset",
    "b_value",
    "cloud_maps",
    "fit_growth",
    "force_segments",
    "force_stats",
    "growth_law",
    "interpolate_mw",
    "macro_parameters",
    "monitoring_points",
    "mw_histogram",
    "open_finished_run",
    "specimen_extent",
    "table3",
    "write_analysis",
]
