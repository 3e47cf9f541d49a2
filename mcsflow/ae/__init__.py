"""Moment-tensor acoustic emission from a run store (paper section 3; issue 6).

Reads ``cracks`` and ``ae_taps`` (``docs/store-layout.md``), clusters cracks into events,
computes moment tensors (eq 17), closed-form eigenvalues (eqs 19-20), M0 (eq 18) and Mw (eq 21)
in parallel over event windows, and writes the ``events`` group.  Never imports the engine.
See ``docs/ae.md``.
"""

from mcsflow.ae.cluster import Clustering, cluster_cracks
from mcsflow.ae.eigen import cubic_coefficients, eig_sym2, eig_sym3, eigvals_sym3
from mcsflow.ae.magnitude import energy_magnitude, moment_magnitude, scalar_moment, source_type_2d
from mcsflow.ae.run import analyse_run, resolve_config
from mcsflow.ae.windows import check_window_max, crack_durations

__all__ = [
    "Clustering",
    "analyse_run",
    "check_window_max",
    "cluster_cracks",
    "crack_durations",
    "cubic_coefficients",
    "eig_sym2",
    "eig_sym3",
    "eigvals_sym3",
    "energy_magnitude",
    "moment_magnitude",
    "resolve_config",
    "scalar_moment",
    "source_type_2d",
]
