"""The one executor of independent runs (sweeps, reproduction seeds, tuning steps): Dask distributed.

:class:`Executor` runs top-level, picklable functions of plain data on Dask workers: by default
an embedded :class:`~distributed.LocalCluster` of worker processes with one thread each, or,
given ``scheduler="tcp://HOST:PORT"``, a running cluster (``dask scheduler`` + ``dask worker``,
or dask-jobqueue). The cluster starts on the first submit, so an executor that is never used
costs nothing. The embedded cluster speaks TLS with a certificate made for it alone, in memory
(:meth:`distributed.security.Security.temporary`), and its scheduler, nannies and workers each require that
certificate of whoever connects: another process of this machine cannot submit code to its workers.
A task that raises is rerun ``retries`` times; a task whose worker dies is rerun on another worker by the
scheduler itself. Closing (or leaving the ``with`` block, Ctrl-C
included) cancels what is still running and stops an embedded cluster's processes.
"""

from __future__ import annotations

import logging
import os
import struct
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from .deadline import DeadlinePassed, call_within
from .errors import DmsnnError

if TYPE_CHECKING:  # distributed is imported on first use: commands that never submit do not pay for it
    from distributed import Client, Future, LocalCluster

RETRIES = 2
CONNECT_TIMEOUT_S = 10
HANDSHAKE_GRACE_S = 5  # on top of CONNECT_TIMEOUT_S: the registration after the TCP connect
LEAN_WORKERS = {
    "distributed.worker.profile.enabled": False,  # the 10 ms stack sampler: no dashboard here to show it
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,  # glibc's default: far fewer syscalls
    "distributed.admin.tick.interval": "1s",  # event-loop watchdog (default 20 ms)
    "distributed.admin.system-monitor.interval": "5s",  # CPU/memory samples for the dashboard (default 500 ms)
}
"""Settings of the embedded cluster's workers: what a run of seconds needs, not a dashboard's sampling."""


class SchedulerError(DmsnnError, ConnectionError):
    """No Dask scheduler answered at the given address, or the connection to it was lost."""


def _dask_version() -> str:
    import distributed

    return str(distributed.__version__)


def default_workers() -> int:
    """The number of cores this process may use (the embedded cluster's default size)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class Executor:
    """Dask client on an embedded cluster of ``workers`` processes, or on the cluster at ``scheduler``."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None, retries: int = RETRIES) -> None:
        if workers is not None and scheduler is not None:
            raise ValueError("give workers (an embedded cluster) or scheduler (a running one), not both")
        self.workers = default_workers() if workers is None and scheduler is None else workers
        self.scheduler = scheduler
        self.retries = retries
        self._cluster: LocalCluster | None = None
        self._client: Client | None = None

    @property
    def client(self) -> Client:
        """The Dask client, started (or connected) on first use."""
        if self._client is None:
            import dask
            from distributed import Client, LocalCluster
            from distributed.security import Security

            if self.scheduler is None:
                with dask.config.set(LEAN_WORKERS):
                    self._cluster = LocalCluster(
                        n_workers=self.workers,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address="127.0.0.1:0",  # its HTTP server (health, metrics) on a free local port
                        silence_logs=logging.ERROR,
                        # mutual TLS with a key and self-signed certificate made now, held in memory and passed to
                        # the worker processes: a plain or foreign client is refused at the handshake
                        security=Security.temporary(),
                    )
                self._client = Client(self._cluster)  # the cluster's security
            else:
                self._client = self._connect(Client)
        return self._client

    def _connect(self, client_type: type[Client]) -> Client:
        """A client of ``self.scheduler``, within a deadline that covers the whole exchange: Dask's own timeout
        covers the TCP connect, not the registration that follows, so a peer that accepts and never answers
        would hold the command for ever."""
        hint = "start one with 'dask scheduler' and give its tcp://HOST:PORT"
        deadline = CONNECT_TIMEOUT_S + HANDSHAKE_GRACE_S
        # a lost connection is reported by the caller (lost_scheduler), in one line: not by the client's own log
        logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
        try:
            return call_within(lambda: client_type(self.scheduler, timeout=CONNECT_TIMEOUT_S), deadline)
        except DeadlinePassed as exc:
            raise SchedulerError(
                f"--scheduler {self.scheduler}: the address accepted the connection but no Dask scheduler answered "
                f"within {deadline} s (is it a Dask scheduler?); {hint}"
            ) from exc
        except OSError as exc:
            raise SchedulerError(
                f"--scheduler {self.scheduler}: no Dask scheduler answered within {CONNECT_TIMEOUT_S} s "
                f"({type(exc).__name__}: {exc}); {hint}"
            ) from exc
        except (ValueError, TypeError, MemoryError, OverflowError, EOFError, struct.error) as exc:
            # what reading a peer's garbled handshake raises: Dask allocates whatever frame size the peer declares
            # before it reads the frame (2^63 bytes: a ValueError from NumPy, 2^45 a MemoryError)
            raise SchedulerError(
                f"--scheduler {self.scheduler}: the peer sent what no Dask scheduler sends ({type(exc).__name__}: "
                f"{str(exc)[:200] or 'a frame larger than memory'}); is it a Dask scheduler of Dask "
                f"{_dask_version()}? {hint}"
            ) from exc

    def lost_scheduler(self, exc: BaseException) -> bool:
        """Whether a task's exception ``exc`` means that the scheduler is gone (every task is then cancelled), not
        that the task failed."""
        if self.scheduler is None or self._client is None:
            return False
        return "scheduler-connection-lost" in str(exc) or self._client.status in ("closing", "closed")

    @property
    def n_workers(self) -> int:
        """Workers that take tasks now: the embedded cluster's size, or those connected to the scheduler (≥ 1)."""
        if self.scheduler is None:
            return int(self.workers or 1)
        return max(1, len(self.client.scheduler_info(n_workers=-1)["workers"]))

    def describe(self) -> str:
        """One line for progress output: where the tasks run."""
        if self.scheduler is None:
            return f"embedded Dask cluster of {self.workers} worker process{'es' if self.workers != 1 else ''}"
        n = self.n_workers
        return f"Dask scheduler {self.scheduler} ({n} worker{'s' if n != 1 else ''} now)"

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Run ``fn(*args)`` on a worker (``fn`` top-level and picklable, ``args`` plain data)."""
        return self.client.submit(fn, *args, retries=self.retries, pure=False)

    @staticmethod
    def as_completed(futures: Iterable[Future]) -> Iterator[Future]:
        """``futures`` in the order they finish."""
        from distributed import as_completed

        return iter(as_completed(list(futures)))

    def map(self, fn: Callable[..., Any], items: Iterable[Any], window: int | None = None) -> Iterator[Any]:
        """``fn(item)`` for each item, yielded in order; at most ``window`` tasks in flight (None: all at once).

        Tasks are submitted ahead of the consumer, so stopping early (leaving the loop) wastes at
        most ``window`` runs: those still in flight are cancelled.
        """
        todo = iter(items)
        pending: deque[Future] = deque()
        try:
            while True:
                while window is None or len(pending) < window:
                    item = next(todo, _END)
                    if item is _END:
                        break
                    pending.append(self.submit(fn, item))
                if not pending:
                    return
                yield pending.popleft().result()
        finally:
            if pending and self._client is not None:
                self._client.cancel(list(pending))

    def close(self) -> None:
        """Disconnect; stop the embedded cluster's worker processes (a running cluster is left running)."""
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_END = object()


@contextmanager
def using(executor: Executor | None, workers: int = 1) -> Iterator[Executor]:
    """``executor`` as it is, or a new embedded one of ``workers`` processes that is closed on exit."""
    if executor is not None:
        yield executor
        return
    with Executor(workers=workers) as own:
        yield own
