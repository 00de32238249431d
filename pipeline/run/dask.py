"""The Dask client of the studies and the design search."""
from __future__ import annotations


def dask_client(scheduler: str | None, n_workers: int):
    """A Dask client on ``scheduler`` (address; returns (client, None)) or on a new local cluster of
    ``n_workers`` single-threaded processes (returns (client, cluster): the caller closes both)."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    # no per-worker memory limit: a fine-level FEA variant needs ≈ 10 GB and a worker's RSS grows
    # over the variants it has run; the "auto" limit (RAM / workers: 11.8 GB here) paused and would
    # have killed (and retried) a fine variant. The OS is the only limit.
    cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, memory_limit=0,
                           env={"OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "0"})
    return Client(cluster), cluster
