"""The explainer's bookkeeping for one executor run, free of ROS so it can be unit-tested.

A :class:`Session` holds M^R, M^H and E, everything the human has been told
or has learned so far (across plans: what was explained stays explained).
For the current plan it holds the schedule of sub-explanations still to give
and which steps were cleared. The explainer node turns messages into calls
of :meth:`Session.start_plan`, :meth:`Session.sync`, :meth:`Session.clear`
and :meth:`Session.learn`, and publishes what they return.

Indices are local to the current plan (0-based; ``len(steps)`` is the end of
the plan). After a replan the plan message carries the executed prefix, and
the core sees the whole trajectory ``prefix + steps``: the human has watched
the prefix happen, so explicability is judged from where it left the world.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from oeg_ros.core.errors import PlanError, PlannerError, UsageError
from oeg_ros.core.explicability import Mode, Quality, plan_quality
from oeg_ros.core.features import Change, apply_changes, delta, mentions
from oeg_ros.core.model import Model, Step, forced_states, validate
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.strategies import STRATEGIES, Reconciler, sort_changes
from oeg_ros.protocol.messages import (
    DuplicateMessage,
    MessageError,
    StaleMessage,
    changes_from_json,
    changes_json,
    is_older,
    step_json,
)

# The explainer also runs without explaining ("none"), to show what would surprise.
NODE_STRATEGIES = (*STRATEGIES, "none")
Log = Callable[[str, str], None]


@dataclass(frozen=True)
class Explanation:
    """One sub-explanation as given on /explanation."""

    plan_id: str
    index: int
    step: Step | None
    changes: tuple[Change, ...]
    sentence: str
    strategy: str
    minimal: bool

    def payload(self) -> dict[str, Any]:
        return {
            "plan_id": self.plan_id,
            "step": step_json(self.index, self.step),
            "changes": changes_json(self.changes),
            "sentence": self.sentence,
            "strategy": self.strategy,
            "minimal": self.minimal,
        }


@dataclass(frozen=True)
class Clearance:
    """The answer to a PENDING step: the explanation to publish first (if any), then the status."""

    plan_id: str
    index: int
    explanation: Explanation | None
    message: str = ""
    earlier: tuple[Change, ...] = ()  # explained for this step before a restart: not said again

    def status_payload(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "plan_id": self.plan_id,
            "index": self.index,
            "status": "CLEARED",
            "changes": changes_json(self.explanation.changes if self.explanation else self.earlier),
        }
        if self.explanation is not None:
            out["minimal"] = self.explanation.minimal
        if self.message:
            out["message"] = self.message[:1000]
        return out


class Session:
    """E_{k-1} and the schedule of the current plan, for one explainer process."""

    def __init__(
        self,
        robot: Model,
        human: Model,
        oracle: Oracle,
        strategy: str = "oeg",
        mode: Mode | str = Mode.TIE_ROBUST,
        narrator: Narrator | None = None,
        log: Log | None = None,
    ) -> None:
        if strategy not in NODE_STRATEGIES:
            raise UsageError(f"unknown strategy {strategy!r}; choose one of {', '.join(NODE_STRATEGIES)}")
        self.robot, self.human, self.oracle = robot, human, oracle
        self.strategy, self.mode = strategy, Mode(mode)
        self.narrator = narrator or Narrator(robot)
        self.delta = frozenset(delta(robot, human))
        self.known: set[Change] = set()
        self.plan_id: str | None = None
        self.prefix: tuple[Step, ...] = ()
        self.steps: tuple[Step, ...] = ()
        self.retired: set[str] = set()
        self.given: dict[int, Explanation] = {}
        self.earlier: dict[int, tuple[Change, ...]] = {}  # steps explained by an earlier explainer
        self.cleared: set[int] = set()
        self.schedule: dict[int, tuple[Change, ...]] | None = {}
        # Scheduled steps whose explanation is the complete fallback (no subset
        # qualified, possible in explicability mode "plan"): sent as not minimal.
        self.not_minimal: set[int] = set()
        self.failure: str | None = None  # why there is no schedule (planner timeout or error)
        self.broken: str | None = None  # why the current plan cannot be explained at all
        self.timeouts = 0
        self.planner_errors = 0
        self._rec: Reconciler | None = None
        self._quality: Quality | None = None
        self._log: Log = log or (lambda _level, _msg: None)

    # -- plan lifecycle --------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.steps)

    def start_plan(self, plan_id: str, prefix: Sequence[Step], steps: Sequence[Step]) -> None:
        """Adopt a new plan and compute its whole sequence of sub-explanations."""
        if plan_id == self.plan_id:
            raise DuplicateMessage(f"plan {plan_id} is already the current plan")
        if self.is_stale(plan_id):
            raise StaleMessage(f"plan {plan_id} was replaced already")
        if self.plan_id is not None:
            self.retired.add(self.plan_id)
        self.plan_id, self.prefix, self.steps = plan_id, tuple(prefix), tuple(steps)
        self.given, self.earlier, self.cleared, self.broken = {}, {}, set(), None
        self._quality = None
        full = self.prefix + self.steps
        try:
            v = validate(self.robot, full)
        except PlanError as err:
            v, self.broken = None, f"plan {plan_id} does not fit the robot model: {err}"
        if v is not None and not v.valid:
            self.broken = f"plan {plan_id} is not a valid plan of the explainer's robot model"
        if self.broken:
            self._rec, self.schedule = None, {}
            self._log("error", self.broken + "; its steps are cleared without explanations")
            return
        self._rec = Reconciler(self.robot, self.human, full, self.oracle, self.mode)
        self._compute(0)

    def remaining(self) -> list[Change]:
        """Return the relevant differences the human has not been told yet."""
        pool = self._rec.relevant if self._rec is not None else tuple(sorted(self.delta, key=lambda c: c.key))
        return [c for c in pool if c not in self.known]

    def _next_index(self) -> int:
        return max(self.cleared) + 1 if self.cleared else 0

    def _compute(self, start: int) -> None:
        """(Re)compute the sub-explanations for local steps ``start..n`` from E as it stands."""
        if self.strategy == "none" or self._rec is None or not self.remaining():
            self.schedule, self.failure = {}, None
            return
        offset = len(self.prefix)
        try:
            if self.strategy in ("oeg", "oeg-minimal"):
                parts = self._rec.online(
                    minimal=self.strategy == "oeg-minimal", given=frozenset(self.known), start=offset + start
                )
                sched = {p.step - offset: p.changes for p in parts}
                not_minimal = {p.step - offset for p in parts if not p.minimal}
            elif start > 0 or self.given or self.earlier:
                sched, not_minimal = {}, set()  # mce/mme: given once, up front, before step 0
            else:
                rec = Reconciler(
                    self.robot, apply_changes(self.human, self.known), self._rec.plan, self.oracle, self.mode
                )
                first = rec.run(self.strategy, 0).parts
                sched = {0: first[0].changes} if first else {}
                not_minimal = {0} if first and not first[0].minimal else set()
        except PlannerError as err:
            self.schedule, self.failure = None, str(err)
            self.timeouts += int(err.timeout)
            self.planner_errors += int(not err.timeout)
            self._log("warn", f"planner failed while explaining plan {self.plan_id} from step {start}: {err}")
            return
        self.schedule, self.failure, self.not_minimal = sched, None, not_minimal
        steps = ", ".join(str(i) for i in sorted(sched)) or "none"
        self._log("info", f"plan {self.plan_id}: explanations before steps {steps} (from step {start})")

    def quality(self) -> Quality | None:
        """How the current plan, from where it starts, compares with M^R's optimum (None: it does not fit M^R).

        Any plan valid in M^R is explained (another executor's planner need
        not be optimal); this says by how much it is not. One h*_R call,
        which the regrets of the explanation need anyway.
        """
        if self._rec is None:
            return None
        if self._quality is None:
            start = forced_states(self.robot, self.prefix)[-1]
            self._quality = plan_quality(self.oracle, self.robot.with_init(start), self.steps)
        return self._quality

    # -- requests ---------------------------------------------------------------
    def is_stale(self, plan_id: str) -> bool:
        """Tell whether ``plan_id`` names a plan that was replaced (seen, or older in the same run)."""
        return plan_id in self.retired or is_older(plan_id, self.plan_id)

    def check_plan(self, plan_id: str) -> None:
        """Raise StaleMessage unless ``plan_id`` is the current plan."""
        if plan_id != self.plan_id:
            what = "an old" if self.is_stale(plan_id) else "an unknown"
            raise StaleMessage(f"message for {what} plan {plan_id} (current: {self.plan_id})")

    def sync(self, plan_id: str, index: int, record: Iterable[Mapping[str, Any]]) -> bool:
        """Adopt what the executor says was explained before step ``index``; recompute if that is news.

        The executor keeps a receipt of every explanation it heard or was
        cleared with, so an explainer restarted mid-plan learns E_{k-1} and
        the steps already cleared from the next announcement, and neither
        repeats nor skips one (even if it died between explaining a step and
        clearing it).
        """
        self.check_plan(plan_id)
        news = False
        for rec in record:
            changes = self._in_delta(changes_from_json(rec["changes"]), "executor record")
            if rec["plan_id"] == plan_id and rec["index"] not in self.given and changes:
                self.earlier.setdefault(rec["index"], tuple(changes))
            for c in changes:
                if c not in self.known:
                    self.known.add(c)
                    news = True
        for i in range(min(index, self.n + 1)):
            if i not in self.cleared:
                self.cleared.add(i)
                # A step cleared without us (restart, or the executor stopped waiting):
                # if we meant to explain something there, the rest must be recomputed.
                news = news or bool(self.schedule and self.schedule.get(i))
        if news:
            self._log("info", f"plan {plan_id}: resuming from step {index} with {len(self.known)} changes known")
            self._compute(index)
        return news

    def clear(self, plan_id: str, index: int) -> Clearance:
        """Return what to publish for PENDING step ``index``: its sub-explanation (if any), then clearance."""
        self.check_plan(plan_id)
        if index > self.n:
            raise MessageError(f"step {index} is beyond the end of plan {plan_id} ({self.n} steps)")
        if index in self.cleared:
            raise DuplicateMessage(f"step {index} of plan {plan_id} is already cleared")
        step = self.steps[index] if index < self.n else None
        message = self.broken or ""
        if self.schedule is None:
            self._compute(index)  # retry: the planner may answer this time
        if self.schedule is None:
            changes, minimal = self._fallback(step), False
            message = f"planner failed ({self.failure}); fallback explanation, not minimal"
        else:
            changes = tuple(c for c in self.schedule.get(index, ()) if c not in self.known)
            minimal = index not in self.not_minimal
        self.cleared.add(index)
        if not changes:
            return Clearance(plan_id, index, None, message, self.earlier.get(index, ()))
        sentence = self.narrator.sentence(changes, step)
        expl = Explanation(plan_id, index, step, tuple(changes), sentence, self.strategy, minimal)
        self.known.update(changes)
        self.given[index] = expl
        return Clearance(plan_id, index, expl, message)

    def _fallback(self, step: Step | None) -> tuple[Change, ...]:
        """Return the remaining differences that touch the step's action, or all that remain."""
        rest = self.remaining()
        action = step.action if step is not None else None
        touching = [c for c in rest if mentions(c, action)]
        return sort_changes(touching or rest, action)

    def learn(self, plan_id: str, changes: Sequence[Change]) -> list[Change]:
        """Apply changes the human learned elsewhere and recompute what is left of the plan."""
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
            self._compute(self._next_index())
        return fresh

    def _in_delta(self, changes: Iterable[Change], what: str) -> list[Change]:
        out = []
        for c in changes:
            if c in self.delta:
                out.append(c)
            else:
                self._log("warn", f"{what}: {c.key} is not a difference between the models; ignored")
        return out
