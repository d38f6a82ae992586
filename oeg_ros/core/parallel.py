"""The parallel map the strategies use to check candidate explanations side by side.

Why threads: a candidate check spends its time waiting for planner calls,
which run in worker processes (see :class:`oeg_ros.planners.pddl_io.UPBackend`
with ``jobs > 1``), so threads that wait are enough and they share the one
cache. Why its own value: whoever runs the work (threads here, a cluster
elsewhere) is a choice of the caller, injected into the oracle as a
:class:`Mapper`; the strategies only ever call ``map``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")


class Mapper(Protocol):
    """Apply a function to every item, returning the results in the items' order."""

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]: ...


@dataclass(frozen=True)
class ThreadMap:
    """Run up to ``jobs`` items at once on threads; one job (or one item) runs inline."""

    jobs: int = 1

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
        if self.jobs <= 1 or len(items) <= 1:
            return [fn(x) for x in items]
        with ThreadPoolExecutor(max_workers=min(self.jobs, len(items))) as pool:
            return list(pool.map(fn, items))
