"""Running the AE tasks on Dask: a loopback LocalCluster by default, or an existing scheduler.

:func:`local_cluster` starts the loopback cluster; the ensembles of :mod:`mcsflow.calibrate`
start theirs with it too."""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from mcsflow.ae.pipeline import Mapper
from mcsflow.errors import RunError

#: the LocalCluster arguments measured safe here (loopback only, warnings-as-errors clean)
LOCAL_CLUSTER_KW: dict[str, Any] = {
    "threads_per_worker": 1,
    "processes": True,
    "host": "127.0.0.1",
    "dashboard_address": "127.0.0.1:0",
    "memory_limit": "4GiB",
    "env": {
        "NUMBA_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
    },
}

#: set before the worker processes start (glibc reads these once): keep freed memory for reuse.
#: distributed's default MALLOC_TRIM_THRESHOLD_=65536 hands every large temporary back to the OS,
#: so each numpy allocation of a task page-faults afresh (measured 3-10x slower numpy here).
PRE_SPAWN_ENV: dict[str, str] = {
    "MALLOC_TRIM_THRESHOLD_": str(1 << 28),
    "MALLOC_MMAP_THRESHOLD_": str(1 << 25),
}
# (NUMBA_NUM_THREADS / OMP_NUM_THREADS go in the workers' ``env`` only: distributed writes the
# pre-spawn variables into this process's os.environ, and numba re-reads its environment at every
# compilation, which then fails with "Cannot set NUMBA_NUM_THREADS ... once the threads have been
# launched". local_cluster also restores os.environ after the cluster has started.)


def local_cluster(
    n_workers: int,
    *,
    numba_threads: int = 1,
    memory_limit: str | int = LOCAL_CLUSTER_KW["memory_limit"],
    config: Mapping[str, Any] | None = None,
) -> Any:
    """Start a ``distributed.LocalCluster`` of ``n_workers`` worker processes with
    :data:`LOCAL_CLUSTER_KW` (``memory_limit`` per worker, 0: no limit; ``numba_threads`` numba
    threads each) and :data:`PRE_SPAWN_ENV`; ``config``: more dask settings for its start.
    ``os.environ`` is as before on return."""
    import os

    import dask
    from dask.distributed import LocalCluster

    env = {**LOCAL_CLUSTER_KW["env"], "NUMBA_NUM_THREADS": str(numba_threads)}
    kw = {**LOCAL_CLUSTER_KW, "memory_limit": memory_limit, "env": env}
    saved = dict(os.environ)
    try:
        with dask.config.set(
            {"distributed.nanny.pre-spawn-environ": PRE_SPAWN_ENV, **(config or {})}
        ):
            return LocalCluster(n_workers=n_workers, silence_logs=logging.CRITICAL, **kw)
    finally:
        os.environ.clear()
        os.environ.update(saved)


@contextlib.contextmanager
def dask_mapper(workers: int | None = None, scheduler: str | None = None) -> Iterator[Mapper]:
    """Yield a :data:`~mcsflow.ae.pipeline.Mapper` that runs tasks on Dask workers.

    ``scheduler``: address of a running scheduler (``tcp://host:port``); otherwise a
    LocalCluster of ``workers`` processes (default: the number of cores) bound to 127.0.0.1.
    Callers that start a cluster from a script need an ``if __name__ == "__main__":`` guard.
    """
    import os

    from dask.distributed import Client

    logging.getLogger("distributed").setLevel(logging.ERROR)
    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout="10s")
        else:
            cluster = local_cluster(workers if workers is not None else (os.cpu_count() or 1))
            client = Client(cluster)
    except (OSError, TimeoutError) as err:
        if cluster is not None:
            cluster.close()
        raise RunError(f"--scheduler {scheduler}: cannot connect to the Dask scheduler") from err

    def mapper(fn: Callable[..., Any], items: Sequence[tuple[Any, ...]]) -> list[Any]:
        if not items:
            return []
        futures = [client.submit(fn, *item, pure=False) for item in items]
        return list(client.gather(futures))

    try:
        yield mapper
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
