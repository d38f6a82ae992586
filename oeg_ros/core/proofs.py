"""What a planner answers (:class:`PlanResult`) and what an answer proves about h* (:class:`Proof`).

Its own module because three layers share these values without sharing
anything else: the planner adapters produce them
(:mod:`oeg_ros.planners.engines`, :mod:`oeg_ros.planners.pddl_io`), the
cache stores them (:mod:`oeg_ros.core.cache`) and the oracle hands them to
the strategies (:mod:`oeg_ros.core.oracle`). A timeout is a status here, not
an exception: the oracle decides what a timeout means for its caller.

Whether an answer is an exact h*, an upper bound, a lower bound or nothing
is decided here and nowhere else (docs/semantics.md, section 6): a search's
end by :func:`from_search`, a planner answer by :attr:`PlanResult.proof`,
and what several proofs give together by ``&``. Everything downstream
(bounds, cache, explicability) reads a :class:`Proof`, never an exit code or
a status.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

from oeg_ros.core.errors import PlannerError
from oeg_ros.core.model import Model, State, Step


class Status(Enum):
    SOLVED = "solved"  # an optimal plan: h* is its cost
    UNSOLVABLE = "unsolvable"  # no plan at all: h* is ∞
    BOUNDED = "bounded"  # neither, but the answer's ``proof`` bounds h* (Backend.below)
    TIMEOUT = "timeout"
    ERROR = "error"


class Claim(Enum):
    """The headline of a :class:`Proof`."""

    EXACT = "exact"  # h* is known (∞: no plan)
    BOUNDS = "bounds"  # a lower and an upper bound that do not meet
    UPPER = "upper bound"  # a valid plan: h* is at most its cost
    LOWER = "lower bound"  # nothing is cheaper than ``low``
    NOTHING = "nothing"


@dataclass(frozen=True)
class Proof:
    """What is proved about h*_M(s): ``low`` <= h* <= ``high``.

    ``plan`` is a valid plan from s that costs ``high`` (None when ``high``
    is ∞, or when h* is ∞). ``by`` names what proved ``low``: the complete
    search, the planner, ``"cache"``, or the caller. ``model`` and ``state``
    say what it is about, when the producer knows (a search result does;
    a bound derived from the cache is about the query that asked).
    """

    low: float = 0.0
    high: float = math.inf
    plan: tuple[Step, ...] | None = None
    by: str = ""
    model: Model | None = field(default=None, compare=False, repr=False)
    state: State | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.low > self.high:
            # Two sound proofs never disagree: the planner and the model (or a bound) do.
            raise PlannerError(f"contradictory proofs about h*: at least {self.low} and at most {self.high}")
        if (self.plan is not None) != (self.high < math.inf):
            raise ValueError("a finite upper bound needs its plan, and only it has one")

    @property
    def claim(self) -> Claim:
        if self.low == self.high:
            return Claim.EXACT
        if self.high < math.inf:
            return Claim.BOUNDS if self.low > 0 else Claim.UPPER
        return Claim.LOWER if self.low > 0 else Claim.NOTHING

    @property
    def exact(self) -> bool:
        return self.low == self.high

    def __and__(self, other: Proof) -> Proof:
        """Both proofs hold: the tighter bound of each side (``other`` about the same model and state)."""
        low, by = (self.low, self.by) if self.low >= other.low else (other.low, other.by)
        high, plan = (self.high, self.plan) if self.high <= other.high else (other.high, other.plan)
        return Proof(low, high, plan, by, self.model or other.model, self.state if self.state is not None
                     else other.state)

    def answer(self, message: str = "") -> PlanResult | None:
        """Return the exact answer this proves (SOLVED or UNSOLVABLE), else None."""
        if not self.exact:
            return None
        if self.plan is None:
            return PlanResult(Status.UNSOLVABLE, message=message, derived=self.by == "cache")
        return PlanResult(Status.SOLVED, int(self.high), self.plan, message=message, derived=self.by == "cache")


NOTHING = Proof()


def upper(cost: int, plan: tuple[Step, ...], by: str = "") -> Proof:
    """A valid plan of ``cost``: h* <= cost."""
    return Proof(high=cost, plan=plan, by=by)


def lower(cost: float, by: str) -> Proof:
    """Nothing cheaper than ``cost`` (∞: no plan at all)."""
    return Proof(low=cost, by=by)


def after_step(before: Proof, cost: int) -> Proof:
    """Return what ``before`` (about s) proves about s' = a(s), for an action a applicable in s costing ``cost``.

    h*(s) <= c(a) + h*(s'), so h*(s') >= h*(s) - c(a): a lower bound only.
    """
    return lower(max(0.0, before.low - cost), before.by) if before.low > cost else NOTHING


def from_search(by: str, complete: bool, bound: int | None, plan: tuple[Step, ...] | None = None,
                cost: int | None = None) -> Proof:
    """Return what one search's end proves: the one place where a search outcome becomes a proof.

    ``complete``: the search is optimal and explores every state below the
    bound it ``took`` (``bound``; None when it took none). Its plan is then
    optimal, and its ending without a plan proves that nothing is cheaper
    than the bound (no plan at all, without one). An incomplete search's
    plan is an upper bound, and its ending without a plan proves nothing.
    The plan is as the search wrote it: the caller validates it.
    """
    if plan is not None:
        assert cost is not None
        return Proof(low=cost if complete else 0.0, high=cost, plan=plan, by=by if complete else "")
    if not complete:
        return NOTHING
    return lower(math.inf if bound is None else bound, by)


@dataclass(frozen=True)
class PlanResult:
    """A planner answer: ``cost`` and ``plan`` are set iff status is SOLVED.

    BOUNDED answers (from :meth:`Backend.below`) carry their bounds in
    ``bounds``; the others' proof follows from the status.
    """

    status: Status
    cost: int | None = None
    plan: tuple[Step, ...] | None = None
    message: str = ""
    derived: bool = False  # answered from cache or bounds, not by a planner call
    bounds: Proof = NOTHING

    @property
    def solvable(self) -> bool:
        return self.status is Status.SOLVED

    @property
    def proof(self) -> Proof:
        """What this answer proves about h*."""
        if self.status is Status.SOLVED:
            assert self.cost is not None and self.plan is not None
            return Proof(self.cost, self.cost, self.plan, "cache" if self.derived else "planner")
        if self.status is Status.UNSOLVABLE:
            return lower(math.inf, "cache" if self.derived else "planner")
        return self.bounds if self.status is Status.BOUNDED else NOTHING


Incumbent = tuple[int, tuple[Step, ...]]
"""The cheapest plan known to be valid from the queried state, with its cost (given to ``takes_incumbent`` backends)."""


class Backend(Protocol):
    """A planner: (model, start state, seconds it may take) -> its answer.

    A backend whose ``takes_incumbent`` attribute is true also takes an
    :data:`Incumbent`, a plan known to be valid from the state: it then only has to look
    for something cheaper, and answers with that plan itself when it proves
    there is nothing cheaper (a symbolic search then skips its last and
    dearest layer). A backend may also have
    ``below(model, state, timeout, bound)``, which asks only whether some
    plan costs less than ``bound``: a BOUNDED answer whose ``bounds`` hold
    *some* plan cheaper than ``bound`` (an upper bound, not necessarily
    optimal) or a lower bound of at least ``bound``, or an exact answer;
    :meth:`oeg_ros.core.oracle.Oracle.cheaper` uses it.
    """

    def __call__(self, model: Model, state: State, timeout: float, /) -> PlanResult: ...
