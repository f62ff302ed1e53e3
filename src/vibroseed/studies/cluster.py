"""The Dask cluster that sweeps and design studies run their cases on, opened in one place.

:func:`open_cluster` starts a local cluster of processes (one single-threaded Dask worker
each; numba threads are set per case) or connects to a running scheduler. The local
cluster's dashboard takes a free port (``:0``), so a second cluster on the machine never
warns about port 8787; a scheduler that does not answer is a :class:`ClusterError` naming
``--scheduler``, never a traceback.
"""

from __future__ import annotations

#: Seconds to wait for a scheduler given with ``--scheduler``.
CONNECT_TIMEOUT = 10.0


class ClusterError(ValueError):
    """No cluster could be had; the message names the option, the value and what is allowed."""


def open_cluster(scheduler: str | None, n_workers: int):
    """``(client, cluster)``: a local cluster of ``n_workers`` processes (``scheduler`` None) or a
    client of the running scheduler at ``scheduler`` (cluster None). Close both when done."""
    from distributed import Client, LocalCluster

    if scheduler is None:
        cluster = LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=40
        )
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT), None
    except (OSError, TimeoutError, ValueError, TypeError) as err:
        raise ClusterError(
            f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_TIMEOUT:g} s "
            f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else 'no detail'}); allowed: the "
            "address of a running scheduler (e.g. tcp://host:8786), or no --scheduler for a local cluster"
        ) from None
