"""Optimal cost-to-goal h*(M, s) for the strategies: cache first, then bounds, then the planner.

Each planner call pays for a process start before any search, so the
oracle answers from what it already knows whenever it soundly can, and
counts every call it does make. It composes three parts, each in its own
module: the answers known so far with model interning
(:mod:`oeg_ros.core.cache`), the bounds derived from them
(:mod:`oeg_ros.core.bounds`), and the parallel map for candidate checks
(:mod:`oeg_ros.core.parallel`). What it adds is the policy: the order of
the three, the time budget of a call, and what a timeout or a crash means
to the caller (a :class:`PlannerError`: no decision can be made without h*).

The planner itself is injected (see :class:`oeg_ros.planners.pddl_io.UPBackend`),
so this module never imports unified-planning.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

from oeg_ros.core import proofs
from oeg_ros.core.bounds import Bounds
from oeg_ros.core.cache import Key, PlanCache
from oeg_ros.core.errors import PlannerError
from oeg_ros.core.model import Model, State, Step
from oeg_ros.core.parallel import Mapper, ThreadMap
from oeg_ros.core.proofs import Backend, Incumbent, PlanResult, Proof, Status

__all__ = ["Backend", "Oracle", "PlanResult", "Proof", "Stats", "Status"]

CALLER = "caller"  # the ``by`` of a lower bound the caller vouches for

# A model on which one call took this long has dear proofs: questions that
# need only *some* plan go to Oracle.cheaper there (explicability.Judge).
# Lower sends cheap models down the greedy path too, whose plans help later
# steps less than optimal ones; higher proves optima where a plan would do.
SLOW_S = 2.0
T = TypeVar("T")
R = TypeVar("R")


@dataclass
class Stats:
    """What the oracle did: real planner calls (and their seconds), cache hits, bound hits."""

    planner_calls: int = 0
    cache_hits: int = 0
    bound_hits: int = 0
    planner_s: float = 0.0


@dataclass
class Oracle:
    """Answer h*(M, s) queries; thread-safe; counts every real planner call."""

    backend: Backend
    timeout: float = 600.0
    jobs: int = 1
    use_cache: bool = True
    use_bounds: bool = True
    progress: Callable[[Stats], None] | None = None
    deadline: float | None = None  # time.monotonic() after which no call starts
    # Answers returned_plan(); must be deterministic, since the plan itself
    # (not just its cost) is the answer there. Defaults to ``backend``.
    plan_backend: Backend | None = None
    # Runs map(); by default ``jobs`` threads.
    mapper: Mapper | None = None
    # Ask a step's two questions as one search (oeg_ros.core.compound; the judge decides when).
    compound: bool = False
    # Refute a step with one proof where a greedy plan shows the human a shortcut (oeg_ros.core.compound.refuted).
    greedy_refute: bool = True
    stats: Stats = field(default_factory=Stats)

    def __post_init__(self) -> None:
        self.cache = PlanCache()
        self._bounds = Bounds(self.cache)
        self._slow: set[int] = set()  # ids of the models a call took SLOW_S or more on
        if self.mapper is None:
            self.mapper = ThreadMap(self.jobs)

    # -- public API -------------------------------------------------------
    def h(
        self, model: Model, state: State, hints: Iterable[Sequence[Step]] = (), lower: int = 0,
        deadline: float | None = None,
    ) -> PlanResult:
        """Return an optimal plan of ``model`` from ``state`` (or UNSOLVABLE).

        ``hints`` are plans known to be worth trying as upper bounds (e.g.
        the rest of the robot's plan); ``lower`` is a lower bound the caller
        knows (e.g. h*(s) - c(a) for a successor of s). ``deadline``
        (``time.monotonic()``) bounds this query's call besides the oracle's
        own: a question answered alongside the scan has its own budget. Raise
        :class:`PlannerError` on a timeout or a crash: the caller cannot
        decide anything without h*.
        """
        key = (self.cache.intern(model), state)
        proved = proofs.lower(lower, CALLER)
        if self.use_cache:
            with self.cache.lock:  # look up, derive and record as one step
                hit = self.cache.exact(key)
                if hit is not None:
                    self.stats.cache_hits += 1
                    return hit
                if self.use_bounds:
                    proved = self._bounds.of(model, key[0], state, hints, proved)
                    derived = proved.answer()
                    if derived is not None:
                        self.stats.bound_hits += 1
                        self.cache.record(key, model, derived)
                        return derived
        # The cheapest plan known goes to the call: a bounded search then only
        # has to prove that nothing is cheaper.
        incumbent = None if proved.plan is None else (int(proved.high), proved.plan)
        return self._call(model, key, returned=False, incumbent=incumbent, deadline=deadline)

    def cheaper(
        self, model: Model, state: State, cost: int, hints: Iterable[Sequence[Step]] = (), lower: int = 0
    ) -> bool:
        """Tell whether some plan of ``model`` from ``state`` costs less than ``cost`` (h* < cost).

        Cheaper than h(): a "yes" needs only some plan, not an optimal one,
        and a backend with ``below`` finds one with a greedy search where
        proving the optimum takes far longer. A "no" needs a proof either
        way. What is learned is kept: the plan found (an upper bound for
        later queries), the lower bound proved, and the exact answer when
        the two meet.
        """
        run = self.backend
        if not (self.use_cache and self.use_bounds and hasattr(run, "below")):
            res = self.h(model, state, hints, lower)
            return res.cost is not None and res.cost < cost
        key = (self.cache.intern(model), state)
        with self.cache.lock:
            hit = self.cache.exact(key)
            if hit is not None:
                self.stats.cache_hits += 1
                return hit.cost is not None and hit.cost < cost
            proved = self._bounds.of(model, key[0], state, hints, proofs.lower(lower, CALLER))
            if proved.low >= cost or proved.high < cost:
                self.stats.bound_hits += 1
                return proved.high < cost
        got = self._call(model, key, returned=False, below=cost).proof & proved
        if not (got.low >= cost or got.high < cost):
            raise PlannerError(f"the planner decided neither h* < {cost} nor h* >= {cost}")
        self._keep(key, model, got)
        return got.high < cost

    def bounds(
        self, model: Model, state: State, hints: Iterable[Sequence[Step]] = (), lower: int = 0
    ) -> Proof:
        """Return what is known about h*(model, state) without a call: exact, bounds, or nothing.

        Callers use it to refute explicability cheaply (see
        :class:`oeg_ros.core.explicability.Judge`).
        """
        proved = proofs.lower(lower, CALLER)
        if not (self.use_cache and self.use_bounds):
            return proved
        key = (self.cache.intern(model), state)
        hit = self.cache.exact(key)
        if hit is not None:
            return hit.proof
        return self._bounds.of(model, key[0], state, hints, proved)

    def is_slow(self, model: Model) -> bool:
        """Tell whether a real call on ``model`` took :data:`SLOW_S` or more (its proofs are dear)."""
        return self.cache.intern(model) in self._slow

    def record_optimal(self, model: Model, state: State, res: PlanResult) -> None:
        """Record an answer proved elsewhere (the robot planner's optimal plan), as if a call had given it.

        The caller vouches for it: the plan must be optimal from ``state``.
        The benchmark gives each strategy the optimum the robot's own
        planner proved, so no strategy pays to prove it again.
        """
        if self.use_cache:
            self.cache.record((self.cache.intern(model), state), model, res)

    def peek(self, model: Model, state: State) -> PlanResult | None:
        """Return the cached exact answer for (model, state) without counting or calling."""
        return self.cache.exact((self.cache.intern(model), state))

    def returned_plan(self, model: Model, state: State) -> PlanResult:
        """Return the plan the planner itself returns from ``state`` (paper-faithful mode).

        Only real answers count here, never derived ones: the point of this
        mode is to compare with the one plan a planner returns.
        """
        key = (self.cache.intern(model), state)
        if self.use_cache:
            with self.cache.lock:
                hit = self.cache.returned(key)
                if hit is not None:
                    self.stats.cache_hits += 1
                    return hit
        return self._call(model, key, returned=True, backend=self.plan_backend)

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
        """Apply ``fn`` to ``items`` with the oracle's mapper (``jobs`` threads), keeping order."""
        assert self.mapper is not None
        return self.mapper.map(fn, items)

    # -- internals --------------------------------------------------------
    def _keep(self, key: Key, model: Model, proof: Proof) -> None:
        """Store what ``proof`` proves about ``key``: the exact answer, or its plan and its lower bound."""
        exact = proof.answer()
        if exact is not None:
            self.cache.record(key, model, exact)
            return
        if proof.plan is not None:
            self.cache.add_plan(key[1], proof.plan)
        if proof.low > 0:
            self.cache.at_least(key, int(proof.low))

    def _call(self, model: Model, key: Key, returned: bool, backend: Backend | None = None,
              incumbent: Incumbent | None = None, below: int | None = None,
              deadline: float | None = None) -> PlanResult:
        """Make one planner call (an optimal plan, or with ``below`` any plan cheaper than it) and count it."""
        start = time.monotonic()
        budget = self.timeout
        for end in (self.deadline, deadline):
            if end is not None:
                budget = min(budget, end - start)
        if budget <= 0:
            raise PlannerError("time budget exhausted before the next planner call", timeout=True)
        run = backend or self.backend
        if below is not None:
            res = run.below(model, key[1], budget, below)  # type: ignore[attr-defined]
        elif incumbent is not None and getattr(run, "takes_incumbent", False):
            res = run(model, key[1], budget, incumbent)  # type: ignore[call-arg]
        else:
            res = run(model, key[1], budget)
        elapsed = time.monotonic() - start
        with self.cache.lock:
            self.stats.planner_calls += 1
            self.stats.planner_s += elapsed
            if elapsed >= SLOW_S:
                self._slow.add(key[0])
        if res.status is Status.TIMEOUT:
            # The budget this call had, which the deadline may have cut below the configured timeout.
            raise PlannerError(res.message or f"planner timed out after {budget:.1f} s", timeout=True)
        if res.status is Status.ERROR:
            raise PlannerError(res.message or "planner failed")
        if self.use_cache and below is None:
            self.cache.record(key, model, res, returned=returned)
        if self.progress is not None:
            self.progress(self.stats)
        return res
