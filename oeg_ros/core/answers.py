"""What a planner answers: a :class:`PlanResult` with an Enum status, and the backend signature.

Its own module because three layers share these values without sharing
anything else: the planner adapters produce them
(:mod:`oeg_ros.planners.pddl_io`), the cache stores them
(:mod:`oeg_ros.core.cache`) and the oracle hands them to the strategies
(:mod:`oeg_ros.core.oracle`). A timeout is a status here, not an exception:
the oracle decides what a timeout means for its caller.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

from oeg_ros.core.model import Model, State, Step


class Status(Enum):
    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
    TIMEOUT = "timeout"
    ERROR = "error"


@dataclass(frozen=True)
class PlanResult:
    """A planner answer: ``cost`` and ``plan`` are set iff status is SOLVED."""

    status: Status
    cost: int | None = None
    plan: tuple[Step, ...] | None = None
    message: str = ""
    derived: bool = False  # answered from cache or bounds, not by a planner call

    @property
    def solvable(self) -> bool:
        return self.status is Status.SOLVED


Backend = Callable[[Model, State, float], PlanResult]
"""A planner: (model, start state, seconds it may take) -> its answer."""
