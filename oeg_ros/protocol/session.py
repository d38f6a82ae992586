"""The explainer's bookkeeping for one executor run, free of ROS so it can be unit-tested.

A :class:`Session` holds M^R, M^H and E, everything the human has been told
or has learned so far (across plans: what was explained stays explained).
For the current plan it holds the :class:`~oeg_ros.protocol.schedule.Schedule`
(what is due where, how far the scan has got) and which steps were cleared.

The session is *anytime*: :meth:`Session.start_plan` computes nothing; the
explicability scan (:meth:`Reconciler.scan`) advances one step per
:meth:`Session.work` call, which the explainer node runs on its own thread
while the robot moves. A PENDING step (:meth:`Session.pending`) is cleared at
once when the scan has decided it, else as soon as a later :meth:`work` call
does: the robot never waits for work on steps it has not reached, and with
``max_wait_s`` never longer than that (:meth:`Session.overdue`). Every
public method takes the session's lock; only the planner work inside
:meth:`work` runs outside it, so a PENDING callback never waits on a planner.

Indices are local to the current plan (0-based; ``len(steps)`` is the end of
the plan). After a replan the plan message carries the executed prefix, and
the core sees the whole trajectory ``prefix + steps``: the human has watched
the prefix happen, so explicability is judged from where it left the world.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

from oeg_ros.core.deadline import safe_changes
from oeg_ros.core.errors import PlannerError, UsageError
from oeg_ros.core.explicability import Mode
from oeg_ros.core.features import Change, apply_changes, delta
from oeg_ros.core.model import Model, Step
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.strategies import (
    STRATEGIES,
    Cancelled,
    Passed,
    Progress,
    Reconciler,
    SubExplanation,
)
from oeg_ros.protocol.clearance import Clearance, Explanation, Worked
from oeg_ros.protocol.messages import (
    DuplicateMessage,
    MessageError,
    StaleMessage,
    changes_from_json,
)
from oeg_ros.protocol.scans import Scan, fallback_changes, learn_optimum, online, unfit, up_front
from oeg_ros.protocol.schedule import Schedule
from oeg_ros.protocol.tracking import PlanTracker, check_turn

# The explainer also runs without explaining ("none"), to show what would surprise.
NODE_STRATEGIES = (*STRATEGIES, "none")
ONLINE = ("oeg", "oeg-minimal")  # the strategies that explain step by step (the others: once, before step 0)
Log = Callable[[str, str], None]
__all__ = ["NODE_STRATEGIES", "Clearance", "Explanation", "Session", "Worked"]


class Session:
    """E_{k-1}, the current plan and its schedule, for one explainer process (thread-safe)."""

    def __init__(
        self,
        robot: Model,
        human: Model,
        oracle: Oracle,
        strategy: str = "oeg",
        mode: Mode | str = Mode.TIE_ROBUST,
        narrator: Narrator | None = None,
        log: Log | None = None,
        follow: str = "",
        max_wait_s: float = 0.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if strategy not in NODE_STRATEGIES:
            raise UsageError(f"unknown strategy {strategy!r}; choose one of {', '.join(NODE_STRATEGIES)}")
        self.robot, self.human, self.oracle = robot, human, oracle
        self.strategy, self.mode = strategy, Mode(mode)
        self.narrator = narrator or Narrator(robot)
        self.delta = frozenset(delta(robot, human))
        self.known: set[Change] = set()
        self.tracker = PlanTracker(follow)  # whose plans are adopted; which are stale (docs/ros.md: the rule)
        self.prefix: tuple[Step, ...] = ()
        self.steps: tuple[Step, ...] = ()
        self.given: dict[int, Explanation] = {}
        self.earlier: dict[int, tuple[Change, ...]] = {}  # steps explained by an earlier explainer
        self.cleared: set[int] = set()
        self.schedule = Schedule()
        self.broken: str | None = None  # why the current plan cannot be explained at all
        self.timeouts = 0
        self.planner_errors = 0
        # The wait bound (docs/deadlines.md): 0 means none. ``clock`` is injected so tests need no sleeps.
        self.max_wait_s, self._clock = max(0.0, float(max_wait_s)), clock
        self.deadlines = 0  # steps cleared with a safe explanation because their check ran out of time
        self.deadline_features = 0  # the changes those explanations gave
        self._since = 0.0  # when the waiting step was first requested
        self._rec: Reconciler | None = None
        self._scan: Scan | None = None
        self._waiting: int | None = None  # the PENDING step the scan has not decided yet
        self._failed_at: dict[int, str] = {}  # steps given a fallback, and why
        self._reasons: dict[int, str] = {}  # why a step's explanation is not minimal: "deadline" or "planner"
        self._lock = threading.RLock()
        self._log: Log = log or (lambda _level, _msg: None)

    # -- plan lifecycle --------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.steps)

    @property
    def plan_id(self) -> str | None:
        return self.tracker.current

    @property
    def failure(self) -> str:
        """Why the last scan stopped early (a planner timeout or error); "" when it did not."""
        return self.schedule.failure

    def start_plan(self, plan_id: str, prefix: Sequence[Step], steps: Sequence[Step], optimal: bool = False) -> None:
        """Adopt a new plan; its scan starts with the next :meth:`work` call (nothing is computed here).

        ``optimal``: the executor proved ``steps`` optimal in M^R from where the prefix left the world, so
        every robot regret of the steps to explain is 0 and M^R's optimum need not be proved again.
        """
        with self._lock:
            self.tracker.adopt(plan_id)  # raises for the current, a stale or another run's plan
            self.prefix, self.steps = tuple(prefix), tuple(steps)
            self.given, self.earlier, self.cleared, self.broken = {}, {}, set(), None
            self.schedule, self._waiting, self._failed_at, self._reasons = Schedule(self.n), None, {}, {}
            full = self.prefix + self.steps
            self.broken = unfit(self.robot, plan_id, full)
            if self.broken:
                self._rec, self._scan, self.schedule = None, None, Schedule.complete(self.n)
                self._log("error", self.broken + "; its steps are cleared without explanations")
                return
            self._rec = Reconciler(self.robot, self.human, full, self.oracle, self.mode, optimal=optimal)
            if optimal:  # what the executor proved, the oracle need not prove again
                learn_optimum(self.oracle, self.robot, self.prefix, self.steps)
            self._restart(0)

    def remaining(self) -> list[Change]:
        """Return the relevant differences the human has not been told yet."""
        with self._lock:
            pool = self._rec.relevant if self._rec is not None else tuple(sorted(self.delta, key=lambda c: c.key))
            return [c for c in pool if c not in self.known]

    def _next_index(self) -> int:
        return max(self.cleared) + 1 if self.cleared else 0

    def _restart(self, start: int, given: Iterable[Change] | None = None) -> None:
        """Start a new scan of local steps ``start..n`` from E as it stands (or ``given``)."""
        known = frozenset(self.known if given is None else given)
        self.schedule = self.schedule.restarted(start)
        rec = self._rec
        if self.strategy == "none" or rec is None or not [c for c in rec.relevant if c not in known]:
            self.schedule, self._scan = Schedule.complete(self.n, self.schedule.due), None
            return
        scan = Scan(iter(()), start, known)
        cancelled = lambda: scan is not self._scan  # noqa: E731 - read without the lock: a reference swap
        if self.strategy in ONLINE:
            scan.items = online(rec, len(self.prefix), start, known, self.strategy == "oeg-minimal", cancelled)
        elif start > 0 or self.given or self.earlier:
            scan.items = iter([Passed(k) for k in range(start, self.n + 1)])  # mce/mme: once, before step 0
        else:
            scan.items = up_front(rec, apply_changes(self.human, known), self.strategy, self.n, cancelled)
        self._scan = scan

    # -- the scan ----------------------------------------------------------------
    def stop(self) -> None:
        """Abandon the current scan (shutting down): it stops at its next candidate check."""
        with self._lock:
            self._scan = None

    def has_work(self) -> bool:
        with self._lock:
            return self._scan is not None

    def work(self) -> Worked:
        """Advance the scan by one step (planner calls happen here, outside the lock); clear what it allows.

        A scan superseded meanwhile (new plan, restart, update) is dropped
        with whatever it found. A planner failure gives the failing step the
        fallback explanation and the scan goes on from the next step.
        """
        with self._lock:
            scan = self._scan
        if scan is None:
            return Worked()
        error: Exception | None = None
        item: Progress | None = None
        try:
            item = next(scan.items)
        except (StopIteration, Cancelled):
            pass  # a cancelled scan was superseded: the check below drops it
        except PlannerError as err:
            error = err
        except Exception as err:  # noqa: BLE001 - a bug in the scan must not leave the robot waiting for ever
            self._log("error", f"scan failed: {type(err).__name__}: {err}\n{traceback.format_exc()}")
            error = err
        with self._lock:
            if scan is not self._scan:
                return Worked(what="superseded")
            if error is not None:
                what = self._failed(scan, error)
            elif item is None:
                self._scan, what = None, "scan complete"
            else:
                self.schedule = self.schedule.advanced(item)
                what = self._took(item)
            if self._scan is scan and self.schedule.done:
                self._scan = None
            return Worked(self._answer_waiting(), what)

    def _took(self, item: Progress) -> str:
        if isinstance(item, Passed):
            return f"step {item.step} needs nothing"
        changes = ", ".join(c.key for c in item.changes) or "nothing"
        self._log("info", f"plan {self.plan_id}: before step {item.step}: {changes}")
        return f"explanation before step {item.step}"

    def _failed(self, scan: Scan, err: Exception) -> str:
        j = self.schedule.scanned
        timeout = isinstance(err, PlannerError) and err.timeout
        self.timeouts += int(timeout)
        self.planner_errors += int(not timeout)
        self._log("warn", f"planner failed while explaining plan {self.plan_id} at step {j}: {err}")
        told = scan.given | self.schedule.told_between(scan.start, j)
        pool = self._rec.relevant if self._rec is not None else tuple(self.delta)
        fallback = fallback_changes(pool, told, self.steps[j].action if j < self.n else None)
        self.schedule = self.schedule.advanced(SubExplanation(j, fallback, minimal=False)).failed(str(err))
        self._failed_at[j], self._reasons[j] = str(err), "planner"
        if not self.schedule.done:
            failure = self.schedule.failure
            self._restart(j + 1, told | set(fallback))
            self.schedule = self.schedule.failed(failure)
        else:
            self._scan = None
        return f"planner failed at step {j}"

    @contextmanager
    def reading(self) -> Iterator[Session]:
        """Hold the session still while a reader looks at several fields (the scan thread writes them)."""
        with self._lock:
            yield self

    def ready(self) -> tuple[Clearance, ...]:
        """Return the clearance of the waiting step if it is decided now (e.g. an update left nothing to scan)."""
        with self._lock:
            return self._answer_waiting()

    def overdue(self) -> tuple[Clearance, ...]:
        """Clear the waiting step with a safe explanation once it has waited ``max_wait_s`` (docs/deadlines.md).

        For the node's timer: no planner call. The scan in flight is
        superseded and a new one goes on from the human model as it now
        stands; the planner call it was in still ends in the oracle's cache.
        """
        with self._lock:
            w = self._waiting
            if w is None or not self.max_wait_s or self._clock() - self._since < self.max_wait_s:
                return ()
            if self.schedule.decided(w) or self._rec is None:
                return self._answer_waiting()
            self._waiting = None
            safe = safe_changes(self._rec, self.known, len(self.prefix) + w)
            self.deadlines, self.deadline_features = self.deadlines + 1, self.deadline_features + len(safe.changes)
            self._log("warn", f"plan {self.plan_id}: step {w} undecided after {self.max_wait_s:g} s; safe explanation "
                      f"({len(safe.changes)} changes, {'proved' if safe.proved else 'all untold'})")
            self.schedule = self.schedule.restarted(w).advanced(SubExplanation(w, safe.changes, minimal=False))
            self._reasons[w] = "deadline"
            self._restart(w + 1, self.known | set(safe.changes))
            return (self._clear(w),)

    def _answer_waiting(self) -> tuple[Clearance, ...]:
        w = self._waiting
        if w is None or not self.schedule.decided(w):
            return ()
        self._waiting = None
        return (self._clear(w),)

    # -- requests ---------------------------------------------------------------
    def is_stale(self, plan_id: str) -> bool:
        """Tell whether ``plan_id`` names a plan that was replaced (seen, or older in the same run)."""
        return self.tracker.is_stale(plan_id)

    def follows(self, plan_id: str) -> bool:
        return self.tracker.follows(plan_id)

    def check_plan(self, plan_id: str) -> None:
        """Raise StaleMessage (ForeignMessage for another run) unless ``plan_id`` is the current plan."""
        self.tracker.check_current(plan_id)

    def passed(self, plan_id: str, index: int) -> None:
        """Note that the executor ran step ``index`` without our clearance (it stopped waiting)."""
        with self._lock:
            self.check_plan(plan_id)
            if index in self.cleared:
                return  # we cleared it after all, late: nothing to catch up on
            check_turn("EXECUTING without clearance", plan_id, index, self.n, self.cleared)
            if self._waiting == index:
                self._waiting = None
            self._adopt(plan_id, index + 1, ())

    def pending(self, plan_id: str, index: int, record: Iterable[Mapping[str, Any]] = ()) -> Clearance | None:
        """Handle a PENDING announcement: adopt the executor's record, then clear the step if decided.

        None means the scan has not decided the step yet; the :meth:`work`
        call that decides it returns its clearance.
        """
        with self._lock:
            self.sync(plan_id, index, record)
            return self.request(plan_id, index)

    def sync(self, plan_id: str, index: int, record: Iterable[Mapping[str, Any]]) -> bool:
        """Adopt what the executor says was explained before step ``index``; rescan if that is news.

        The executor keeps a receipt of every explanation it heard or was
        cleared with, and of what answers told, so an explainer restarted
        mid-plan learns E_{k-1} and the steps already cleared from the next
        announcement, and neither repeats nor skips one (even if it died
        between explaining a step and clearing it). Steps cleared without
        this session are never scanned.
        """
        with self._lock:
            self.check_plan(plan_id)
            check_turn("PENDING", plan_id, index, self.n, self.cleared)
            return self._adopt(plan_id, index, record)

    def _adopt(self, plan_id: str, index: int, record: Iterable[Mapping[str, Any]]) -> bool:
        with self._lock:
            news = False
            for rec in record:
                changes = self._in_delta(changes_from_json(rec["changes"]), "executor record")
                # What an answer told is known from then on, but explained no step (as after tell()).
                answered = rec.get("kind") == "answer"
                mine = not answered and rec["plan_id"] == plan_id and rec["index"] <= self.n
                if mine and rec["index"] not in self.given and changes:
                    self.earlier.setdefault(rec["index"], tuple(changes))
                for c in changes:
                    if c not in self.known:
                        self.known.add(c)
                        news = True
            skipped = False
            for i in range(min(index, self.n + 1)):
                if i not in self.cleared:
                    self.cleared.add(i)
                    skipped = True
                    # A step cleared without us (restart, or the executor stopped waiting):
                    # if we meant to explain something there, the rest must be recomputed.
                    news = news or self.schedule.at(i) is not None
            if news:
                self._log("info", f"plan {plan_id}: resuming from step {index} with {len(self.known)} changes known")
            if (news or (skipped and not self.schedule.decided(index - 1))) and self.broken is None:
                self._restart(index)  # (no skipped step is worth scanning)
            return news

    def request(self, plan_id: str, index: int) -> Clearance | None:
        """Clear PENDING step ``index`` if the schedule has decided it; else note that it waits (None)."""
        with self._lock:
            self.check_plan(plan_id)
            if index > self.n:
                raise MessageError(f"step {index} is beyond the end of plan {plan_id} ({self.n} steps)")
            if index in self.cleared:
                raise DuplicateMessage(f"step {index} of plan {plan_id} is already cleared")
            if not self.schedule.decided(index):
                if self._waiting != index:  # a re-announcement keeps the first request's time
                    self._waiting, self._since = index, self._clock()
                return None
            return self._clear(index)

    def clear(self, plan_id: str, index: int) -> Clearance:
        """Clear step ``index``, doing in this thread the scan work it still needs (tests, batch use)."""
        got = self.request(plan_id, index)
        while got is None:
            if not self.has_work():
                raise RuntimeError(f"step {index} is undecided and no scan is running")  # a bug, not bad input
            got = next((c for c in self.work().clearances if c.index == index), None)
        return got

    def _clear(self, index: int) -> Clearance:
        plan_id = self.plan_id
        assert plan_id is not None
        step = self.steps[index] if index < self.n else None
        message = self.broken or ""
        part = self.schedule.at(index)
        changes = tuple(c for c in part.changes if c not in self.known) if part is not None else ()
        minimal = part is None or part.minimal
        reason = "" if minimal else self._reasons.get(index, "no_subset")
        if reason == "planner":
            message = f"planner failed ({self._failed_at[index]}); fallback explanation, not minimal"
        elif reason == "deadline":
            message = f"step {index} was not decided within {self.max_wait_s:g} s; safe explanation, not minimal"
        self.cleared.add(index)
        if not changes:
            return Clearance(plan_id, index, None, message, self.earlier.get(index, ()))
        sentence = self.narrator.sentence(changes, step, self.prefix + self.steps)
        expl = Explanation(plan_id, index, step, tuple(changes), sentence, self.strategy, minimal, reason)
        self.known.update(changes)
        self.given[index] = expl
        return Clearance(plan_id, index, expl, message)

    def learn(self, plan_id: str, changes: Sequence[Change]) -> list[Change]:
        """Apply changes the human learned elsewhere and rescan what is left of the plan."""
        with self._lock:
            if self.is_stale(plan_id):
                raise StaleMessage(f"human model update for the old plan {plan_id}")
            relevant = self._in_delta(changes, "human model update")
            if not relevant:
                raise MessageError("human model update names no difference between the robot and human models")
            fresh = [c for c in relevant if c not in self.known]
            if not fresh:
                raise DuplicateMessage("human model update tells nothing new")
            self.known.update(fresh)
            if self.plan_id is not None and self.broken is None:
                self._restart(self._next_index())
            return fresh

    def tell(self, changes: Iterable[Change]) -> list[Change]:
        """Note changes an answer told the person (a why-not); rescan the rest of the plan if any is news.

        Like :meth:`learn`, but an answer is not a request: nothing new, or
        an answer about a plan since replaced, is no error.
        """
        with self._lock:
            fresh = [c for c in changes if c in self.delta and c not in self.known]
            if fresh:
                self.known.update(fresh)
                self._log("info", f"an answer told {len(fresh)} change(s); the rest of the plan is rescanned")
                if self.plan_id is not None and self.broken is None:
                    self._restart(self._next_index())
            return fresh

    def _in_delta(self, changes: Iterable[Change], what: str) -> list[Change]:
        out = []
        for c in changes:
            if c in self.delta:
                out.append(c)
            else:
                self._log("warn", f"{what}: {c.key} is not a difference between the models; ignored")
        return out
