"""Where independent work runs: the interface the package's parallel parts are given, not a pool of its own.

Planner calls (through the planner backend) and whole runs (``oeg bench``,
``oeg report``) are independent of each other, so they can run anywhere that
can run a picklable function: a local process pool by default
(:class:`oeg_ros.planners.pools.ProcessPool`), or a Dask cluster spanning
machines (:class:`oeg_ros.planners.pools.DaskPool`). Both satisfy
:class:`Pool`; the core never imports either, and stays free of
dependencies. Candidate checks stay on threads of their own process
(:meth:`oeg_ros.core.oracle.Oracle.map`): they share the oracle's cache,
which is the point of checking them together; their planner calls are what
travels.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, TypeVar

R = TypeVar("R")
R_co = TypeVar("R_co", covariant=True)


class Pending(Protocol[R_co]):
    """A submitted call: ``concurrent.futures.Future`` and ``distributed.Future`` both are."""

    def result(self, timeout: float | None = None) -> R_co: ...


class Pool(Protocol):
    """Run picklable functions elsewhere, ``workers`` at a time.

    ``submit`` must not block; ``map`` keeps the order of ``items``; a call
    that fails raises its error from ``result()``.
    """

    @property
    def workers(self) -> int: ...

    def submit(self, fn: Callable[..., R], /, *args: Any, **kwargs: Any) -> Pending[R]: ...

    def map(self, fn: Callable[..., R], items: Sequence[Any]) -> list[R]: ...

    def close(self) -> None: ...
