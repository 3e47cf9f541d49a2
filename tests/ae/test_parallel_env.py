"""Starting a local Dask cluster must not change this process's environment.

distributed writes its pre-spawn variables into os.environ of the process that starts the
nannies; numba re-reads NUMBA_* variables at every compilation, so a leaked NUMBA_NUM_THREADS
breaks every later compilation in the process ("Cannot set NUMBA_NUM_THREADS ...").
"""

from __future__ import annotations

import os

from mcsflow.ae.parallel import dask_mapper


def _square(x: int) -> int:
    return x * x


def test_local_cluster_leaves_the_environment_alone() -> None:
    before = dict(os.environ)
    with dask_mapper(workers=1) as mapper:
        assert mapper(_square, [(2,), (3,)]) == [4, 9]
    assert dict(os.environ) == before
