"""Optimal cost-to-goal h*(M, s) with a cache, bounds and a call counter.

Each planner call costs 0.3-1 s of process start before any search, so the
oracle answers from what it already knows whenever it soundly can:

* exact hits: the same (model, state) was asked, or lies on an optimal plan
  returned earlier (every suffix of an optimal plan is optimal);
* bounds: for STRIPS models without negative preconditions, a model M0 that
  relaxes M (fewer preconditions and deletes, more adds, fewer goals, lower
  costs) from a superset state s0 ⊇ s has h*_M0(s0) <= h*_M(s). A known plan
  valid in M from s gives an upper bound. When the two meet, h* is known.

The planner itself is injected (see :class:`oeg_ros.planners.pddl_io.UPBackend`), so
this module never imports unified-planning.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from enum import Enum
from typing import TypeVar

from oeg_ros.core.errors import PlannerError
from oeg_ros.core.model import ActionSchema, Model, State, Step, repair, validate

T = TypeVar("T")
R = TypeVar("R")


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


@dataclass
class Stats:
    planner_calls: int = 0
    cache_hits: int = 0
    bound_hits: int = 0
    planner_s: float = 0.0

    def as_dict(self) -> dict[str, float | int]:
        return {
            "planner_calls": self.planner_calls,
            "cache_hits": self.cache_hits,
            "bound_hits": self.bound_hits,
            "planner_s": round(self.planner_s, 3),
        }


def _model_key(model: Model) -> tuple[tuple[ActionSchema, ...], frozenset[tuple[str, ...]]]:
    # h*(M, s) depends on the actions and the goal only: the state is given.
    return model.actions, model.goal


def relaxes(m0: Model, m: Model) -> bool:
    """Tell whether every plan of ``m`` from s is a plan of ``m0`` from any s0 ⊇ s, no dearer."""
    if m0.uses_negation or m.uses_negation:
        return _model_key(m0) == _model_key(m)
    if not m0.goal <= m.goal:
        return False
    for a0, a in zip(m0.actions, m.actions):
        if a0.never and not a.never:
            return False
        if not (a0.pre <= a.pre and a0.add >= a.add and a0.cost <= a.cost):
            return False
        if not (a0.delete - a0.add) <= (a.delete - a.add):
            return False
    return True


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
    stats: Stats = field(default_factory=Stats)

    def __post_init__(self) -> None:
        self._lock = threading.Lock()
        self._exact: dict[tuple[int, State], PlanResult] = {}
        self._returned: dict[tuple[int, State], PlanResult] = {}
        self._entries: dict[int, list[tuple[State, int | None]]] = {}
        self._ids: dict[object, int] = {}
        self._models: dict[int, Model] = {}
        self._relax: dict[tuple[int, int], bool] = {}
        self._plans_at: dict[State, set[tuple[Step, ...]]] = {}

    # -- public API -------------------------------------------------------
    def h(
        self, model: Model, state: State, hints: Iterable[Sequence[Step]] = (), lower: int = 0
    ) -> PlanResult:
        """Return an optimal plan of ``model`` from ``state`` (or UNSOLVABLE).

        ``hints`` are plans known to be worth trying as upper bounds (e.g.
        the rest of the robot's plan); ``lower`` is a lower bound the caller
        knows (e.g. h*(s) - c(a) for a successor of s). Raise
        :class:`PlannerError` on a timeout or a crash: the caller cannot
        decide anything without h*.
        """
        key = (self._id(model), state)
        if self.use_cache:
            with self._lock:
                hit = self._exact.get(key)
                if hit is not None:
                    self.stats.cache_hits += 1
                    return hit
                if self.use_bounds:
                    derived = self._from_bounds(model, key[0], state, hints, lower)
                    if derived is not None:
                        self.stats.bound_hits += 1
                        self._record(model, key[0], state, derived)
                        return derived
        return self._call(model, state, key, store_returned=False)

    def peek(self, model: Model, state: State) -> PlanResult | None:
        """Return the cached exact answer for (model, state) without counting or calling."""
        with self._lock:
            return self._exact.get((self._id(model), state))

    def returned_plan(self, model: Model, state: State) -> PlanResult:
        """Return the plan the planner itself returns from ``state`` (paper-faithful mode).

        Only real answers count here, never derived ones: the point of this
        mode is to compare with the one plan a planner returns.
        """
        key = (self._id(model), state)
        if self.use_cache:
            with self._lock:
                hit = self._returned.get(key)
                if hit is not None:
                    self.stats.cache_hits += 1
                    return hit
        return self._call(model, state, key, store_returned=True, backend=self.plan_backend)

    def map(self, fn: Callable[[T], R], items: Sequence[T]) -> list[R]:
        """Apply ``fn`` to ``items`` on up to ``jobs`` threads, keeping order."""
        if self.jobs <= 1 or len(items) <= 1:
            return [fn(x) for x in items]
        with ThreadPoolExecutor(max_workers=min(self.jobs, len(items))) as pool:
            return list(pool.map(fn, items))

    # -- internals --------------------------------------------------------
    def _id(self, model: Model) -> int:
        """Intern the model's (actions, goal) key: hashing it once per query, not per entry."""
        mkey = _model_key(model)
        mid = self._ids.get(mkey)
        if mid is None:
            mid = self._ids.setdefault(mkey, len(self._ids))
            self._models.setdefault(mid, model)
        return mid

    def _call(
        self,
        model: Model,
        state: State,
        key: tuple[int, State],
        store_returned: bool,
        backend: Backend | None = None,
    ) -> PlanResult:
        start = time.monotonic()
        budget = self.timeout
        if self.deadline is not None:
            budget = min(budget, self.deadline - start)
            if budget <= 0:
                raise PlannerError("time budget exhausted before the next planner call", timeout=True)
        res = (backend or self.backend)(model, state, budget)
        elapsed = time.monotonic() - start
        with self._lock:
            self.stats.planner_calls += 1
            self.stats.planner_s += elapsed
            if res.status is Status.TIMEOUT:
                raise PlannerError(res.message or f"planner timed out after {self.timeout:g} s", timeout=True)
            if res.status is Status.ERROR:
                raise PlannerError(res.message or "planner failed")
            if self.use_cache:
                self._record(model, key[0], state, res)
                if store_returned:
                    self._returned[key] = res
        if self.progress is not None:
            self.progress(self.stats)
        return res

    def _record(self, model: Model, mkey: int, state: State, res: PlanResult) -> None:
        self._models.setdefault(mkey, model)
        entries = self._entries.setdefault(mkey, [])
        if res.status is Status.UNSOLVABLE:
            self._exact[(mkey, state)] = res
            entries.append((state, None))
            return
        assert res.plan is not None and res.cost is not None
        self._plans_at.setdefault(state, set()).add(res.plan)
        # Every suffix of an optimal plan is optimal from the state it starts in.
        # A derived answer's suffixes go to the exact cache only: the entries
        # scanned for lower bounds would grow with every lattice model.
        s, cost = state, res.cost
        for i in range(len(res.plan) + 1):
            k = (mkey, s)
            if k not in self._exact or self._exact[k].derived:
                self._exact[k] = PlanResult(Status.SOLVED, cost, res.plan[i:], derived=res.derived or i > 0)
            if not res.derived or i == 0:
                entries.append((s, cost))
            if i < len(res.plan):
                ga = model.ground(res.plan[i])
                s, cost = ga.apply(s), cost - ga.cost

    def _relaxes(self, k0: int, k: int, model: Model) -> bool:
        rk = (k0, k)
        known = self._relax.get(rk)
        if known is None:
            known = self._relax[rk] = k0 == k or relaxes(self._models[k0], model)
        return known

    def bounds(
        self, model: Model, state: State, hints: Iterable[Sequence[Step]] = (), lower: int = 0
    ) -> tuple[float, float]:
        """Return (lower, upper) bounds on h*(model, state) from what is known, without a call.

        ``inf`` as the lower bound means known unsolvable; as the upper bound,
        no valid plan is known. Callers use it to refute explicability
        cheaply (see :class:`oeg_ros.core.explicability.Judge`).
        """
        if not (self.use_cache and self.use_bounds):
            return 0.0, math.inf
        with self._lock:
            hit = self._exact.get((self._id(model), state))
            if hit is not None:
                exact = math.inf if hit.cost is None else float(hit.cost)
                return exact, exact
            low, best = self._bounds(model, self._id(model), state, hints, lower)
        return low, math.inf if best is None else float(best[0])

    def _bounds(
        self, model: Model, mkey: int, state: State, hints: Iterable[Sequence[Step]], lower: int
    ) -> tuple[float, tuple[int, tuple[Step, ...]] | None]:
        low: float = lower
        for k0, entries in self._entries.items():
            if not self._relaxes(k0, mkey, model):
                continue
            for s0, c0 in entries:
                if s0 >= state:
                    if c0 is None:
                        return math.inf, None
                    low = max(low, c0)
        best: tuple[int, tuple[Step, ...]] | None = None
        for plan in (*map(tuple, hints), *self._plans_at.get(state, ())):
            v = validate(model, plan, state)
            if not v.valid and v.failed_step is not None:
                # A plan of a more permissive model often fails only for an
                # argument the effects do not depend on: reground it.
                fixed = repair(model, plan, state)
                if fixed is not None:
                    plan, v = fixed, validate(model, fixed, state)
            if v.valid and (best is None or v.cost < best[0]):
                best = (v.cost, plan)
        return low, best

    def _from_bounds(
        self, model: Model, mkey: int, state: State, hints: Iterable[Sequence[Step]], lower: int
    ) -> PlanResult | None:
        low, best = self._bounds(model, mkey, state, hints, lower)
        if low == math.inf:
            return PlanResult(Status.UNSOLVABLE, derived=True)
        if best is not None and best[0] <= low:
            return PlanResult(Status.SOLVED, best[0], best[1], derived=True)
        return None
