"""The two places heavy work can run: local worker processes (the default) or a Dask cluster.

Both implement :class:`oeg_ros.core.pool.Pool`. Work sent to either must be
a module-level function with picklable arguments (frozen models, states and
plans are). UP is not thread-safe within a process, so every worker process
runs one call at a time: locally by construction, on Dask by starting workers
with ``--nthreads 1`` (a worker with more threads still gives correct answers,
since :func:`oeg_ros.planners.pddl_io.solve` serialises its calls, but no
speed). :func:`open_pool` turns a ``--cluster`` address into a pool.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from oeg_ros.core.errors import UsageError
from oeg_ros.core.pool import Pending, Pool

R = TypeVar("R")
CONNECT_TIMEOUT_S = 10.0  # a reachable scheduler answers in well under a second


class ProcessPool:
    """Local worker processes, started on first use with ``spawn`` (the caller may be a threaded ROS node)."""

    def __init__(self, workers: int) -> None:
        self._workers = max(1, workers)
        self._pool: Any = None

    @property
    def workers(self) -> int:
        return self._workers

    def _executor(self) -> Any:
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            ctx = multiprocessing.get_context("spawn")
            self._pool = ProcessPoolExecutor(max_workers=self._workers, mp_context=ctx)
        return self._pool

    def submit(self, fn: Callable[..., R], /, *args: Any, **kwargs: Any) -> Pending[R]:
        future: Pending[R] = self._executor().submit(fn, *args, **kwargs)
        return future

    def map(self, fn: Callable[..., R], items: Sequence[Any]) -> list[R]:
        return list(self._executor().map(fn, items))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None


class DaskPool:
    """A Dask distributed cluster: ``address`` is its scheduler (``tcp://host:8786``)."""

    def __init__(self, address: str, client: Any = None) -> None:
        self._own = client is None  # a client handed in is its owner's to close
        if client is None:
            try:
                from distributed import Client
            except ImportError as err:  # pragma: no cover - a pinned dependency
                raise UsageError("--cluster needs the 'distributed' package (pip install distributed)") from err
            try:
                client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            except (OSError, TimeoutError, ValueError) as err:
                raise UsageError(f"cannot reach the Dask scheduler at {address}: {' '.join(str(err).split())}") \
                    from None
        self.address = address
        self.client = client

    @property
    def workers(self) -> int:
        """Worker processes (not threads): each runs one planner call at a time."""
        return max(1, len(self.client.nthreads()))

    def submit(self, fn: Callable[..., R], /, *args: Any, **kwargs: Any) -> Pending[R]:
        # pure=False: two equal calls are two calls (a planner call has a time
        # budget; Dask must not merge it with an earlier one). Keyword
        # arguments are bound first, so none can clash with submit()'s own.
        call = functools.partial(fn, **kwargs) if kwargs else fn
        future: Pending[R] = self.client.submit(call, *args, pure=False)
        return future

    def map(self, fn: Callable[..., R], items: Sequence[Any]) -> list[R]:
        futures = [self.submit(fn, item) for item in items]
        return [f.result() for f in futures]

    def close(self) -> None:
        if self._own:
            self.client.close()


def open_pool(cluster: str | None, jobs: int) -> Pool:
    """Return the pool for ``--cluster ADDRESS`` (Dask) or, without one, ``jobs`` local processes."""
    if cluster:
        return DaskPool(cluster)
    return ProcessPool(jobs)


CLUSTER_HELP = ("Dask scheduler address (tcp://HOST:8786): run the independent work on its workers "
                "(start them with --nthreads 1); default: local processes")
