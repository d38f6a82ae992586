"""What a planner answers: a :class:`PlanResult` with an Enum status, and the backend signature.

Its own module because three layers share these values without sharing
anything else: the planner adapters produce them
(:mod:`oeg_ros.planners.pddl_io`), the cache stores them
(:mod:`oeg_ros.core.cache`) and the oracle hands them to the strategies
(:mod:`oeg_ros.core.oracle`). A timeout is a status here, not an exception:
the oracle decides what a timeout means for its caller.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Protocol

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


Known = tuple[int, tuple[Step, ...]]
"""A plan known to be valid from the queried state, with its cost: an upper bound on h*."""


class Backend(Protocol):
    """A planner: (model, start state, seconds it may take) -> its answer.

    A backend whose ``bounded`` attribute is true also takes ``known``, a
    valid plan from the state: it then only has to look for something
    cheaper, and answers with ``known`` itself when it proves there is
    nothing cheaper. For a symbolic search that skips its last and dearest
    layer (rovers p08 M^R: 14 s instead of 20 s). A backend may also have
    ``below(model, state, timeout, bound)``: SOLVED with *some* plan cheaper
    than ``bound`` (not necessarily optimal), or UNSOLVABLE when nothing is
    cheaper; :meth:`oeg_ros.core.oracle.Oracle.cheaper` uses it.
    """

    def __call__(self, model: Model, state: State, timeout: float, /) -> PlanResult: ...
