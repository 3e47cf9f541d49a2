"""mcsflow: 2-D bonded DEM of microbial cemented sand (MICP) with moment-tensor acoustic emission.

The pipeline is config (TOML) -> specimen -> engine + loading -> run store (Zarr) -> analysis.
See README.md and docs/ for the data flow and the import rules between subpackages.
"""

from mcsflow._version import __version__

__all__ = ["__version__"]
