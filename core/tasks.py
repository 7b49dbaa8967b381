"""Where parallel work runs: an existing Dask cluster (``--scheduler``), a local one, or here.

``--scheduler ADDRESS`` (or ``HORIZON_BENCH_SCHEDULER``) connects to a cluster the user started
(``dask scheduler``, ``dask worker ADDRESS`` on any machines with the project installed);
``--workers N`` (N > 1) starts a ``LocalCluster`` of N single-threaded worker processes; with
neither, work runs in this process. Tasks never assume a shared filesystem: they get what they
read and return what they make (``render.remote``, ``detector.remote``).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from horizon_bench.core.errors import HorizonBenchError

SCHEDULER_ENV = "HORIZON_BENCH_SCHEDULER"


def scheduler_address(option: str | None) -> str | None:
    """The scheduler to use: the option, else ``$HORIZON_BENCH_SCHEDULER``, else None (no cluster)."""
    address = option if option is not None else os.environ.get(SCHEDULER_ENV)
    if address is None:
        return None
    address = address.strip()
    if not address:
        raise HorizonBenchError(f"--scheduler (or ${SCHEDULER_ENV}) is empty; give ADDRESS as tcp://HOST:PORT")
    return address


@contextlib.contextmanager
def open_client(workers: int = 1, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client on the scheduler at ``scheduler``, or on a local cluster of ``workers``
    processes (``workers`` > 1), or None (``workers`` 1, no scheduler: run in this process)."""
    if scheduler is None and workers <= 1:
        yield None
        return
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            # Dask's own setting bounds the wait (30 s unless DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT says otherwise).
            client = Client(scheduler)
        except (OSError, TimeoutError, ValueError) as exc:
            raise HorizonBenchError(
                f"--scheduler {scheduler}: no Dask scheduler answers there ({str(exc).splitlines()[0]:.120});"
                " start one with  dask scheduler  and workers with  dask worker ADDRESS"
            ) from None
        with client:
            yield client
        return
    with (
        LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        yield client


def map_tasks(
    client: Any,
    fn: Callable[..., Any],
    shared: Sequence[Any],
    calls: Sequence[tuple],
    progress: Callable[[int], None] | None = None,
) -> list[Any]:
    """``[fn(*shared, *call) for call in calls]``, in order: here when ``client`` is None, else as
    Dask tasks with ``shared`` sent to the cluster once. ``progress(n)`` after each finished call."""
    if client is None:
        out = []
        for call in calls:
            out.append(fn(*shared, *call))
            if progress:
                progress(1)
        return out
    from distributed import as_completed

    sent = client.scatter(list(shared), broadcast=False) if shared else []
    futures = [client.submit(fn, *sent, *call, pure=False) for call in calls]
    for _ in as_completed(futures):
        if progress:
            progress(1)
    return [f.result() for f in futures]
