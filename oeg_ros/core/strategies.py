"""Explanation strategies: mce, mme, oeg and oeg-minimal (docs/semantics.md, "Strategies").

Search is by increasing size over the non-vacuous differences, in the
deterministic tie order of docs/semantics.md, so the first set that passes is the
answer. Candidate checks go through one :class:`Judge`, so every h* the
planner ever computed is reused across candidates.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from itertools import combinations

from oeg_ros.core.explicability import Judge, Mode
from oeg_ros.core.features import Change, apply_changes, delta, is_vacuous, mentions
from oeg_ros.core.model import Model, Step
from oeg_ros.core.oracle import Oracle

STRATEGIES = ("oeg", "oeg-minimal", "mce", "mme")
Changes = frozenset[Change]


class Cancelled(Exception):
    """A search was abandoned because its answer is no longer wanted (raised between candidate checks)."""


@dataclass(frozen=True)
class SubExplanation:
    """e_k with the 0-based step it precedes (``len(plan)``: before reporting done)."""

    step: int
    changes: tuple[Change, ...]
    minimal: bool = True  # False: no subset qualified, all remaining differences are given


@dataclass(frozen=True)
class Passed:
    """Progress of the online scan: step ``step`` (0-based) needs no sub-explanation before it."""

    step: int


Progress = Passed | SubExplanation  # one item of Reconciler.scan per step


@dataclass(frozen=True)
class Result:
    strategy: str
    mode: Mode
    plan: tuple[Step, ...]
    plan_cost: int
    parts: tuple[SubExplanation, ...]

    @property
    def total_features(self) -> int:
        return sum(len(p.changes) for p in self.parts)

    @property
    def changes(self) -> Changes:
        return frozenset(c for p in self.parts for c in p.changes)


def sort_changes(changes: Iterable[Change], action: str | None = None) -> tuple[Change, ...]:
    return tuple(sorted(changes, key=lambda c: (not mentions(c, action), c.key)))


class Reconciler:
    """Hold M^R, M^H, π* and Δ; answer every strategy for that triple."""

    def __init__(
        self,
        robot: Model,
        human: Model,
        plan: Sequence[Step],
        oracle: Oracle,
        mode: Mode = Mode.TIE_ROBUST,
        progress: Callable[[str], None] | None = None,
        naive: bool = False,
        cancelled: Callable[[], bool] | None = None,
        optimal: bool = False,
    ) -> None:
        self.robot, self.human = robot, human
        self.plan = tuple(plan)
        self.oracle = oracle
        self.mode = Mode(mode)
        # With M^R the judge allows each step the robot's own regret, so a plan
        # that is not optimal in M^R is explained per docs/semantics.md (for an
        # optimal one this costs the one h*_R(I) that checking it did already).
        # ``optimal``: the caller knows the plan optimal in M^R from where it judges (an optimal
        # executor's plan): every robot regret is 0, and no proof of M^R's optimum is needed.
        self.judge = Judge(oracle, self.plan, self.mode, naive=naive, robot=None if optimal else robot)
        self.delta = delta(robot, human)
        # Vacuous differences change no transition: never candidates, never
        # explained. ``naive`` (the benchmark's baseline) keeps them all.
        self.relevant = tuple(c for c in self.delta if naive or not is_vacuous(c, robot, human))
        self._models: dict[Changes, Model] = {}
        self._progress = progress or (lambda _msg: None)
        # Polled between candidate checks: the explainer abandons a search for
        # a plan or human model that has been replaced (raises Cancelled).
        self._cancelled = cancelled or (lambda: False)

    def model(self, changes: Iterable[Change]) -> Model:
        """Return M^H + changes, memoised."""
        key = frozenset(changes)
        if key not in self._models:
            self._models[key] = apply_changes(self.human, key)
        return self._models[key]

    def models(self) -> list[tuple[Changes, Model]]:
        """Return the human models built so far with the changes each adds to M^H (a snapshot, for other threads)."""
        return list(self._models.copy().items())

    def run(self, strategy: str, cost: int) -> Result:
        if strategy == "mce":
            parts = self._up_front(self.mce())
        elif strategy == "mme":
            parts = self._up_front(self.mme())
        elif strategy in ("oeg", "oeg-minimal"):
            parts = self.online(minimal=strategy == "oeg-minimal")
        else:
            raise ValueError(f"unknown strategy {strategy!r}; choose one of {', '.join(STRATEGIES)}")
        return Result(strategy, self.mode, self.plan, cost, tuple(parts))

    # -- up-front baselines -------------------------------------------------
    def _up_front(self, changes: Changes | None) -> list[SubExplanation]:
        if changes is None:
            return [SubExplanation(0, sort_changes(self.relevant), minimal=False)]
        return [SubExplanation(0, sort_changes(changes))] if changes else []

    def mce(self) -> Changes | None:
        """Return a smallest E such that π* is optimal in M^H + E (None: no E qualifies)."""
        return self._first(self._candidates(self.relevant, None, 0), lambda e: self._good(e))

    def mme(self) -> Changes | None:
        """Return a smallest E such that π* stays optimal in M^H + E' for all E ⊆ E' ⊆ Δ."""
        return self._first(
            self._candidates(self.relevant, None, 0),
            lambda e: all(self._good(e | x) for x in _subsets(set(self.relevant) - e)),
        )

    def _good(self, changes: Changes) -> bool:
        return self.judge.plan_within_regret(self.model(changes))

    # -- online --------------------------------------------------------------
    def online(
        self, minimal: bool = False, given: Iterable[Change] = (), start: int = 0
    ) -> list[SubExplanation]:
        """Return the sub-explanations for steps ``start..n`` given E_{k-1} = ``given``.

        ``start`` is the first step not yet covered, so the explainer node can
        resume mid-plan or after the human learned something elsewhere. This
        is the batch form of :meth:`scan`: the same parts, all at once.
        """
        return [p for p in self.scan(minimal, given, start) if isinstance(p, SubExplanation)]

    def scan(
        self, minimal: bool = False, given: Iterable[Change] = (), start: int = 0,
        cancelled: Callable[[], bool] | None = None,
    ) -> Iterator[Progress]:
        """Yield the online strategy's progress step by step, as soon as each piece is known.

        ``Passed(j)``: step j needs no sub-explanation (it is explicable in the
        human model of that moment); a :class:`SubExplanation` e_k: step t_k
        needs it. Every step from ``start`` to the end gets exactly one of the
        two, in order, so a consumer may clear step j as soon as it has seen
        j's item: the anytime explainer lets the robot move while the rest is
        searched. Each item costs only the work of its own step.
        ``cancelled`` (default: the reconciler's) is polled between candidate
        checks; when it says so the scan raises :class:`Cancelled`.
        """
        stop = cancelled or self._cancelled
        known: Changes = frozenset(given)
        found = 0
        lo = start  # the first step after t_{k-1}: e_k must keep lo..t_k explicable
        for t in range(start, len(self.plan) + 1):
            if self.judge.explicable(self.model(known), t):
                yield Passed(t)
                continue
            found += 1
            self._progress(f"step {t} not explicable; searching e_{found}")
            rest = [c for c in self.relevant if c not in known]
            action = self.plan[t].action if t < len(self.plan) else None
            if minimal:
                ok = self._explains_step(known, t)
            else:
                ok = self._explains_prefix(known, rest, lo, t, stop)
            e = self._first(self._candidates(rest, action, 1), ok, stop)
            if e is None:
                # Only possible in mode "plan", where M^R itself need not make
                # the planner return the robot's step: say everything left.
                self._progress(f"no subset makes step {t} explicable; giving all {len(rest)} remaining")
                e = frozenset(rest)
                yield SubExplanation(t, sort_changes(e, action), minimal=False)
            else:
                yield SubExplanation(t, sort_changes(e, action))
            known |= e
            lo = t + 1

    def _explains_step(self, known: Changes, t: int) -> Callable[[Changes], bool]:
        return lambda e: self.judge.explicable(self.model(known | e), t)

    def _explains_prefix(
        self, known: Changes, rest: Sequence[Change], lo: int, t: int, stop: Callable[[], bool]
    ) -> Callable[[Changes], bool]:
        def keeps(e: Changes, x: Changes) -> bool:
            if stop():
                raise Cancelled("search abandoned")
            return self.judge.first_inexplicable(self.model(known | e | x), lo, t) is None

        def ok(e: Changes) -> bool:
            # Every model between M^H+E+e and M^R must keep steps lo..t
            # explicable, so later sub-explanations cannot undo this one.
            others = [c for c in rest if c not in e]
            return all(keeps(e, x) for x in _subsets(others))

        return ok

    # -- search helpers -------------------------------------------------------
    def _candidates(self, pool: Sequence[Change], action: str | None, min_size: int) -> Iterator[Changes]:
        for size in range(min_size, len(pool) + 1):
            combos = sorted(
                combinations(pool, size),
                key=lambda cs: (sum(not mentions(c, action) for c in cs), sorted(c.key for c in cs)),
            )
            for cs in combos:
                yield frozenset(cs)

    def _first(
        self, candidates: Iterator[Changes], ok: Callable[[Changes], bool], stop: Callable[[], bool] | None = None
    ) -> Changes | None:
        """Return the first candidate that passes, checking ``jobs`` candidates at a time.

        None means none passed, which tie-robust semantics rules out (the
        full Δ always qualifies) but the paper-faithful mode does not.
        """
        stop = stop or self._cancelled
        jobs = max(1, self.oracle.jobs)
        checked = 0
        while True:
            if stop():
                raise Cancelled("search abandoned")
            window = [c for _, c in zip(range(jobs), candidates)]
            if not window:
                return None
            verdicts = self.oracle.map(ok, window) if jobs > 1 else [ok(window[0])]
            for cand, verdict in zip(window, verdicts):
                checked += 1
                if verdict:
                    return cand
            if checked % 20 == 0:
                self._progress(f"{checked} candidates checked, {self.oracle.stats.planner_calls} planner calls")


def _subsets(pool: Iterable[Change]) -> Iterator[Changes]:
    """Yield every subset of ``pool``, smallest first (cheap failures are found early)."""
    items = sorted(pool, key=lambda c: c.key)
    for size in range(len(items) + 1):
        for cs in combinations(items, size):
            yield frozenset(cs)
