"""The Dask client of ensembles and calibrations.

By default a LocalCluster of worker *processes* bound to 127.0.0.1, one task at a time per
worker, each worker with ``NUMBA_NUM_THREADS`` set so that workers x threads does not exceed the
cores; ``--scheduler ADDR`` connects to a cluster that already runs (a batch cluster started with
dask-jobqueue, say), whose workers bring their own settings.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass

from mcsflow.errors import ConfigError, RunError


@dataclass(frozen=True, slots=True)
class ClusterSpec:
    """How to get workers: ``scheduler`` (an address) or a LocalCluster of ``workers``."""

    workers: int | None = None
    scheduler: str | None = None
    threads: int | None = None
    retries: int = 2

    def __post_init__(self) -> None:
        if self.workers is not None and self.scheduler is not None:
            raise ConfigError("--workers and --scheduler: give one of them, not both")
        if self.workers is not None and self.workers < 1:
            raise ConfigError(f"--workers {self.workers}: must be at least 1")
        if self.threads is not None and self.threads < 1:
            raise ConfigError(f"--threads {self.threads}: must be at least 1")
        if self.retries < 0:
            raise ConfigError(f"--retries {self.retries}: must be 0 or more")

    def local_workers(self) -> int:
        """Workers of the LocalCluster (default: as many as cores, at most 4)."""
        return self.workers if self.workers is not None else max(1, min(4, os.cpu_count() or 1))

    def member_threads(self) -> int:
        """numba threads of one member (default: the cores shared out among the workers)."""
        if self.threads is not None:
            return self.threads
        if self.scheduler is not None:
            return 1
        return max(1, (os.cpu_count() or 1) // self.local_workers())


@contextlib.contextmanager
def dask_client(spec: ClusterSpec) -> Iterator[object]:
    """Yield a ``distributed.Client`` for ``spec``; the LocalCluster is closed afterwards."""
    from dask.distributed import Client

    from mcsflow.ae.parallel import local_cluster

    logging.getLogger("distributed").setLevel(logging.ERROR)
    cluster = None
    client = None
    try:
        if spec.scheduler:
            client = Client(spec.scheduler, timeout="10s")
        else:
            cluster = local_cluster(
                spec.local_workers(),
                numba_threads=spec.member_threads(),
                memory_limit=0,
                # a worker that dies (killed, out of memory) takes its task with it: the
                # scheduler resubmits it this many times before it reports KilledWorker
                config={"distributed.scheduler.allowed-failures": spec.retries},
            )
            client = Client(cluster)
    except (OSError, TimeoutError) as err:
        if cluster is not None:
            cluster.close()
        where = f"--scheduler {spec.scheduler}" if spec.scheduler else "LocalCluster"
        raise RunError(f"{where}: cannot start or reach the Dask scheduler ({err})") from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
