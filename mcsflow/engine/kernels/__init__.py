"""Numba kernels of the DEM engine: numpy, numba and math only (never imports mcsflow).

Parallel kernels are also called from serial compiled code, which does not start numba's thread
pool by itself (a segfault otherwise): start it once here. (The threading layer is chosen in
``mcsflow.engine.__init__``, which always runs first.)
"""

from numba.np.ufunc.parallel import _launch_threads

_launch_threads()
