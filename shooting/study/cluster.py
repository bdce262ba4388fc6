"""Where the independent solves of a pipeline run: Dask distributed, or in this process.

:func:`open_client` yields a client with ``submit(fn, *args, key=...)`` (arguments may be the
futures of earlier submissions: a task runs once its inputs are done), ``as_completed`` and a
``scheduler`` description:

* ``scheduler`` given (``tcp://host:8786``): an existing Dask scheduler, e.g. a cluster started
  with dask-jobqueue on SLURM/PBS or any Dask deployment;
* ``workers > 1``: a :class:`distributed.LocalCluster` of ``workers`` single-threaded processes
  on this machine (the solves hold the GIL: threads would not run them in parallel);
* ``workers == 1``: :class:`SerialClient`, the same interface evaluated in this process, in
  submission order (no Dask needed; profiles and cheap tests).

Both record when each task ran: ``timeline()`` lists ``{"key", "worker", "start", "stop"}``
(seconds since the epoch; on Dask from the scheduler's task stream), the profile of a pipeline.

Nothing here is cruise-specific.
"""
from __future__ import annotations

import logging
import os
import time
from contextlib import contextmanager

__all__ = ["open_client", "shared_cluster", "SerialClient", "Done", "default_workers"]


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class Done:
    """A computation already evaluated (the future of :class:`SerialClient`)."""

    def __init__(self, key, value=None, error=None):
        self.key, self._value, self._error = key, value, error

    def result(self):
        if self._error is not None:
            raise self._error
        return self._value

    def done(self) -> bool:
        return True

    @property
    def status(self) -> str:
        return "error" if self._error is not None else "finished"


class SerialClient:
    """:func:`open_client`'s interface evaluated at once, in this process."""

    scheduler = "serial (this process)"
    workers = 1

    def __init__(self):
        self._timeline = []

    def submit(self, fn, *args, key=None, priority=0, **kw):
        """``fn(*args, **kw)`` now; ``priority`` is Dask's and means nothing here (submission order)."""
        args = [a.result() if isinstance(a, Done) else a for a in args]
        kw = {k: (v.result() if isinstance(v, Done) else v) for k, v in kw.items()}
        t0 = time.time()
        try:
            return Done(key, fn(*args, **kw))
        except Exception as exc:  # raised again by result(), as a Dask future does
            return Done(key, error=exc)
        finally:
            self._timeline.append(dict(key=key, worker="this process", start=t0, stop=time.time()))

    def timeline(self) -> list:
        """When each task ran: ``[{"key", "worker", "start", "stop"}]`` in submission order."""
        return list(self._timeline)

    @staticmethod
    def as_completed(futures):
        return iter(list(futures))


class _DaskClient:
    """A :class:`distributed.Client` with the interface above."""

    def __init__(self, client, description: str, workers: int):
        self.client, self.scheduler, self.workers = client, description, workers
        self._since = time.time()
        try:
            client.get_task_stream()  # primes the scheduler's task-stream plugin
        except Exception:  # noqa: BLE001 - a scheduler without it: no timeline, the tasks still run
            self._since = None

    def submit(self, fn, *args, key=None, priority=0, **kw):
        return self.client.submit(fn, *args, key=key, pure=False, priority=priority, **kw)

    def timeline(self) -> list:
        """When each task ran, from the scheduler's task stream: ``[{"key", "worker", "start",
        "stop"}]`` sorted by start (empty when the scheduler keeps no task stream)."""
        if self._since is None:
            return []
        try:
            data = self.client.get_task_stream(start=self._since)
        except Exception:  # noqa: BLE001
            return []
        rows = []
        for rec in data:
            for ss in rec.get("startstops", ()):
                if ss.get("action") == "compute":
                    rows.append(dict(key=str(rec.get("key")), worker=str(rec.get("worker")),
                                     start=float(ss["start"]), stop=float(ss["stop"])))
        return sorted(rows, key=lambda r: r["start"])

    @staticmethod
    def as_completed(futures):
        from distributed import as_completed

        return as_completed(list(futures))


#: the clusters of :func:`shared_cluster` blocks, innermost last: ``(distributed.Client, description, n)``
_SHARED = []


def _local_cluster(n: int):
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return cluster, Client(cluster)


@contextmanager
def shared_cluster(workers: int | None = None):
    """A LocalCluster of ``workers`` processes (default :func:`default_workers`) that every
    :func:`open_client` inside the block asking for that many local workers uses, instead of
    starting and closing its own: the pipelines of one run (``shooting reproduce``) then pay the
    cluster's start, and each worker's imports and kernel load, once (~7 s a cluster on 2 cores).
    Each :func:`open_client` still gets its own client object, whose ``timeline`` starts when it
    was opened.  With one worker there is no cluster (the pipelines run in this process)."""
    n = workers or default_workers()
    if n == 1:
        yield None
        return
    cluster, client = _local_cluster(n)
    _SHARED.append((client, f"LocalCluster ({n} worker processes, shared)", n))
    try:
        yield client
    finally:
        _SHARED.pop()
        client.close()
        cluster.close()


@contextmanager
def open_client(scheduler: str | None = None, workers: int | None = None):
    """A client (see the module docstring); a LocalCluster started here is closed on exit.

    ``workers`` defaults to :func:`default_workers`.  With a ``scheduler`` address the workers
    are those of that cluster (``workers`` is then only reported).  Inside a
    :func:`shared_cluster` block with as many workers, its cluster (left open on exit).
    """
    if scheduler is None and (workers or default_workers()) == 1:
        yield SerialClient()
        return
    if scheduler is None and _SHARED and _SHARED[-1][2] == (workers or default_workers()):
        yield _DaskClient(*_SHARED[-1])
        return
    from distributed import Client

    if scheduler is not None:
        client = Client(scheduler)
        try:
            n = len(client.scheduler_info().get("workers", {}))
            yield _DaskClient(client, scheduler, n)
        finally:
            client.close()
        return
    n = workers or default_workers()
    cluster, client = _local_cluster(n)
    try:
        yield _DaskClient(client, f"LocalCluster ({n} worker processes)", n)
    finally:
        client.close()
        cluster.close()
