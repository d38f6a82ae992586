"""A simulated person watching the robot, free of ROS so it can be unit-tested.

The observer holds its own human model and every change it has been told
(on /explanation) or has learned elsewhere (/human_model/update). At each
step it judges, with the core's :class:`Judge`, whether that step is
explicable to it at that moment; an inexplicable step is a surprise.

Like the explainer it follows one executor run (a
:class:`~oeg_ros.protocol.tracking.PlanTracker`), judges each step once and
in order, and keeps every per-plan structure bounded (evictions counted).
"""

from __future__ import annotations

from collections import OrderedDict, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from oeg_ros.core.errors import ModelError
from oeg_ros.core.explicability import Judge, Mode
from oeg_ros.core.features import Change, apply_changes
from oeg_ros.core.model import Model, Step
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.prediction import predicted_plan, share
from oeg_ros.protocol.messages import DuplicateMessage, MessageError, OutOfTurnMessage, StaleMessage, step_json
from oeg_ros.protocol.tracking import PlanTracker, check_turn, is_older

OFFER_LIMIT = 1000
OFFER_STEPS = 50_000
"""Plans received but not yet started that are kept, and their steps in all.

A person who lags behind the executor (0 s steps, a slow judgement) has every
plan the executor published since; `oeg soak` lags by dozens. The step budget
bounds the memory whatever the plans' sizes (each plan has at most 10000)."""
Heard = tuple[str, int, tuple[str, ...]]  # plan_id, step, the keys of the changes explained
HELD_LIMIT = 1024
"""Explanations held for a step still to come (or a plan not yet received)."""


SURPRISES_LISTED = 100  # the summary names this many surprising steps, and counts them all
SHARES_KEPT = 10_000  # the summary lists the shares of this many last steps, and averages them all


@dataclass
class Tally:
    """What the observer has seen over the whole run (all plans)."""

    steps: int = 0
    explanations: int = 0
    plans: int = 0
    surprises: int = 0
    late: int = 0  # explanations that arrived after their step had started
    surprised_at: list[dict[str, Any]] = field(default_factory=list)  # the first SURPRISES_LISTED
    # The human-study measure per step: the last SHARES_KEPT steps, and the
    # running sum and count of all of them (a long mission stays bounded).
    shares: deque[float | None] = field(default_factory=lambda: deque(maxlen=SHARES_KEPT))
    share_sum: float = 0.0
    share_count: int = 0

    def add_share(self, value: float | None) -> None:
        self.shares.append(value)
        if value is not None:
            self.share_sum += value
            self.share_count += 1

    @property
    def mean_share(self) -> float | None:
        """The mean of every step's share that could be computed, as prediction.overall gives it."""
        return round(self.share_sum / self.share_count, 3) if self.share_count else None




class Observer:
    """The human model plus what it was told; judges each step as it is executed."""

    def __init__(
        self, human: Model, oracle: Oracle, mode: Mode | str = Mode.TIE_ROBUST, follow: str = "",
        robot: Model | None = None,
    ) -> None:
        self.human, self.oracle, self.mode = human, oracle, Mode(mode)
        # M^R, for its regrets: a plan that is not optimal there (another executor's) is
        # judged per docs/semantics.md; without it every plan is taken to be optimal in M^R.
        self.robot = robot
        self.changes: set[Change] = set()  # everything it knows now
        self.told: set[Change] = set()  # what explanations told it
        self.model = human
        self.tracker = PlanTracker(follow)
        self.prefix: tuple[Step, ...] = ()
        self.steps: tuple[Step, ...] = ()
        self.offered: OrderedDict[str, tuple[tuple[Step, ...], tuple[Step, ...]]] = OrderedDict()
        # Keyed by (plan_id, step, the changes' keys): a second, different explanation for a step
        # (another node's, forged or not) is heard too, and cannot shut the real one out.
        self.held: OrderedDict[Heard, tuple[tuple[Change, ...], Any]] = OrderedDict()
        self.heard: set[Heard] = set()  # of the current plan
        self.judged: set[int] = set()  # steps of the current plan judged already
        self.summarized = False  # the current plan's summary was given
        self.tally = Tally()
        self._judge: Judge | None = None
        self._evicted = 0

    @property
    def plan_id(self) -> str | None:
        return self.tracker.current

    @property
    def evicted(self) -> int:
        """How many remembered plans or held explanations were dropped to keep within the bounds."""
        return self._evicted + self.tracker.evicted

    @property
    def features(self) -> int:
        return len(self.told)

    def offer(self, plan_id: str, prefix: Sequence[Step], steps: Sequence[Step]) -> None:
        """Take in a plan; it becomes current when its first step is seen (messages may overtake)."""
        if plan_id in self.offered:
            raise DuplicateMessage(f"plan {plan_id} was received already")
        self.tracker.check_new(plan_id)
        self.offered[plan_id] = (tuple(prefix), tuple(steps))
        while len(self.offered) > OFFER_LIMIT or sum(len(st) for _, st in self.offered.values()) > OFFER_STEPS:
            old, _ = self.offered.popitem(last=False)
            self.tracker.retire(old)
            self._evicted += 1

    def is_stale(self, plan_id: str) -> bool:
        return self.tracker.is_stale(plan_id)

    def follows(self, plan_id: str) -> bool:
        return self.tracker.follows(plan_id)

    def knows(self, plan_id: str) -> bool:
        return plan_id == self.plan_id or plan_id in self.offered

    def switch(self, plan_id: str) -> list[Any]:
        """Make ``plan_id`` current if it is not; return the notes of explanations applied on the way.

        Explanations still held for other plans (an old plan's, or a late
        joiner's history) are taken in now: the person heard them earlier.
        """
        if plan_id == self.plan_id:
            return []
        self.tracker.check_followed(plan_id)
        if self.is_stale(plan_id):
            raise StaleMessage(f"message for the old plan {plan_id}")
        if plan_id not in self.offered:
            raise StaleMessage(f"message for plan {plan_id}, which was never received")
        self.prefix, self.steps = self.offered[plan_id]
        self.tracker.adopt(plan_id)
        # Plans of the run older than this one are over. Newer ones stay offered: a person
        # who lags behind the executor may have received the next plan before this one began.
        for old in [k for k in self.offered if is_older(k, plan_id)]:
            self.tracker.retire(old)
            del self.offered[old]
        self.offered.pop(plan_id)
        self.heard, self.judged, self.summarized = set(), set(), False
        self._judge = Judge(self.oracle, self.prefix + self.steps, self.mode, robot=self.robot)
        self.tally.plans += 1
        # Held for a plan before this one, or never received (a late joiner's history): heard already.
        return self._take(lambda key: key[0] != plan_id and key[0] not in self.offered)

    def check_plan(self, plan_id: str) -> None:
        if plan_id != self.plan_id:
            self.tracker.check_followed(plan_id)
            raise StaleMessage(f"message for plan {plan_id}, not the current plan {self.plan_id}")

    def receive(
        self, plan_id: str, index: int, changes: Sequence[Change], note: Any = None, late: bool = False
    ) -> None:
        """Hold one explanation until its step comes (see :meth:`due`); ``late``: sent after its step started."""
        key = (plan_id, index, tuple(sorted(c.key for c in changes)))
        self.tracker.check_followed(plan_id)
        if self.is_stale(plan_id):
            raise StaleMessage(f"explanation for the old plan {plan_id}")
        if key in self.heard or key in self.held:
            raise DuplicateMessage(f"this explanation for step {index} of plan {plan_id} was received already")
        known = self.steps if plan_id == self.plan_id else self.offered.get(plan_id, (None, None))[1]
        if known is not None and index > len(known):
            raise MessageError(f"explanation for step {index}, beyond the end of plan {plan_id}")
        try:
            apply_changes(self.model, changes)
        except ModelError as err:
            raise MessageError(f"explanation cannot apply to the human model: {err}") from None
        self.held[key] = (tuple(changes), note)
        while len(self.held) > HELD_LIMIT:
            self.held.popitem(last=False)
            self._evicted += 1
        self.tally.late += int(late)

    def due(self, plan_id: str, index: int) -> list[Any]:
        """Apply the held explanations of this plan up to step ``index``; return their notes in order.

        Explanations are taken in at their step, not on arrival: a backlog on
        one topic must not let the person hear e_k before seeing step k-1.
        """
        self.check_plan(plan_id)
        return self._take(lambda key: key[0] == plan_id and key[1] <= index)

    def _take(self, which: Callable[[Heard], bool]) -> list[Any]:
        notes = []
        for key in sorted(k for k in self.held if which(k)):
            changes, note = self.held.pop(key)
            self._apply(changes)
            self.told.update(changes)
            if key[0] == self.plan_id:
                self.heard.add(key)
            self.tally.explanations += 1
            notes.append(note)
        return notes

    def learn(self, changes: Sequence[Change]) -> list[Change]:
        """Take in changes learned elsewhere (not counted as explanations)."""
        fresh = self._apply(changes)
        if not fresh:
            raise DuplicateMessage("human model update tells nothing new")
        return fresh

    def _apply(self, changes: Sequence[Change]) -> list[Change]:
        fresh = [c for c in changes if c not in self.changes]
        try:
            model = apply_changes(self.model, fresh)
        except ModelError as err:
            raise MessageError(f"cannot apply changes to the human model: {err}") from None
        self.model = model
        self.changes.update(fresh)
        return fresh

    def has_received(self, plan_id: str, index: int, changes: Sequence[Change] = ()) -> bool:
        """Tell whether an explanation for the step came (with exactly ``changes``, if given)."""
        if changes:
            return (plan_id, index, tuple(sorted(c.key for c in changes))) in (self.held.keys() | self.heard)
        return any(k[:2] == (plan_id, index) for k in (*self.held, *self.heard))

    def step(self, index: int) -> Step | None:
        return self.steps[index] if index < len(self.steps) else None

    def check_turn(self, plan_id: str, index: int) -> None:
        """Raise unless step ``index`` of the current plan is the one to judge next.

        Each step is judged once, in order; only the first step judged of a
        plan may be any step (a mock human started mid-plan joins there).
        """
        self.check_plan(plan_id)
        check_turn("EXECUTING", plan_id, index, len(self.steps), self.judged)

    def check_end(self, plan_id: str) -> None:
        """Raise unless the end of the current plan was judged and its summary not given yet."""
        self.check_plan(plan_id)
        if self.summarized:
            raise DuplicateMessage(f"plan {plan_id} was summarised already")
        if len(self.steps) not in self.judged:
            raise OutOfTurnMessage(f"end of plan {plan_id} reported before its end was executed")

    def judge(self, plan_id: str, index: int) -> bool:
        """Return whether step ``index`` is explicable now; count it (and any surprise)."""
        self.check_turn(plan_id, index)
        assert self._judge is not None
        self.judged.add(index)
        k = len(self.prefix) + index
        ok = self._judge.explicable(self.model, k)
        if index < len(self.steps):
            self.tally.steps += 1
        if not ok:
            self.tally.surprises += 1
        if not ok and len(self.tally.surprised_at) < SURPRISES_LISTED:
            self.tally.surprised_at.append(dict(step_json(index, self.step(index)), plan_id=plan_id))
        return ok

    def predict(self, plan_id: str, index: int) -> float:
        """Return share_k for step ``index``: how much of the robot's rest the human predicts now (counted).

        Called after :meth:`judge` with the same model (docs/benchmarks.md: "The human-study measure").
        """
        self.check_plan(plan_id)
        if self._judge is None or not 0 <= index < len(self.steps):
            raise MessageError(f"step {index} is not an action of plan {plan_id}")
        k = len(self.prefix) + index
        rest = self._judge.plan[k:]
        state = self._judge.states(self.model)[k]
        value = share(rest, predicted_plan(self.oracle, self.model, state, rest, self.mode is Mode.PLAN))
        self.tally.add_share(round(value, 3))
        return value

    def could_not_predict(self) -> None:
        self.tally.add_share(None)

    def summary(self) -> dict[str, Any]:
        self.summarized = True
        t = self.tally
        return {
            "kind": "summary",
            "plan_id": self.plan_id or "none",
            "steps": t.steps,
            "explanations": t.explanations,
            "features": self.features,
            "surprises": t.surprises,
            "surprised_at": [{k: v for k, v in s.items() if k != "plan_id"} for s in t.surprised_at],
            "plans": t.plans,
            **({"late": t.late} if t.late else {}),
            "predicted_share": t.mean_share,
            "predicted_shares": list(t.shares),
        }


def summary_line(summary: dict[str, Any]) -> str:
    """Return the closing line of the demo (its format is relied upon)."""
    s = summary
    late = f" late={s['late']}" if "late" in s else ""
    return (
        f"summary: steps={s['steps']} explanations={s['explanations']} "
        f"features={s['features']} surprises={s['surprises']}{late}"
    )


def prediction_line(summary: dict[str, Any]) -> str:
    """Return the human-study measure as the demo prints it, after the summary line."""
    shares = " ".join("-" if v is None else f"{v:.2f}" for v in summary.get("predicted_shares", ()))
    value = summary.get("predicted_share")
    return f"predicted share: {'-' if value is None else f'{value:.3f}'} (per step: {shares or 'none'})"
