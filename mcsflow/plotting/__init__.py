"""Figures of the paper's section 4 (matplotlib, no pyplot) and ParaView export (pyvista, lazy).

Every ``plot_*`` function takes the data objects of :mod:`mcsflow.analysis` and returns a
:class:`matplotlib.figure.Figure`; :func:`write_report` renders all of them plus
``summary.json``. :mod:`mcsflow.plotting.vtk` (``--vtk``) needs the optional pyvista extra.
"""

from mcsflow.plotting._figure import new_figure, save
from mcsflow.plotting.cloud_maps import plot_cloud_map
from mcsflow.plotting.crack_growth import plot_crack_growth
from mcsflow.plotting.force_chains import plot_force_chains
from mcsflow.plotting.magnitude import plot_gutenberg_richter, plot_mw_histogram
from mcsflow.plotting.report import render_figures, write_report
from mcsflow.plotting.stress_strain import plot_stress_strain

__all__ = [
    "new_figure",
    "plot_cloud_map",
    "plot_crack_growth",
    "plot_force_chains",
    "plot_gutenberg_richter",
    "plot_mw_histogram",
    "plot_stress_strain",
    "render_figures",
    "save",
    "write_report",
]
