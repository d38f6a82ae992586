"""A simulated person watching the robot, free of ROS so it can be unit-tested.

The observer holds its own human model and every change it has been told
(on /explanation) or has learned elsewhere (/human_model/update). At each
step it judges, with the core's :class:`Judge`, whether that step is
explicable to it at that moment; an inexplicable step is a surprise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from oeg_ros.core.errors import ModelError
from oeg_ros.core.explicability import Judge, Mode
from oeg_ros.core.features import Change, apply_changes
from oeg_ros.core.model import Model, Step
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.prediction import overall, predicted_plan, share
from oeg_ros.protocol.messages import DuplicateMessage, MessageError, StaleMessage, is_older, step_json


@dataclass
class Tally:
    """What the observer has seen over the whole run (all plans)."""

    steps: int = 0
    explanations: int = 0
    plans: int = 0
    late: int = 0  # explanations that arrived after their step had started
    surprised_at: list[dict[str, Any]] = field(default_factory=list)
    shares: list[float | None] = field(default_factory=list)  # the human-study measure, per step


class Observer:
    """The human model plus what it was told; judges each step as it is executed."""

    def __init__(
        self, human: Model, oracle: Oracle, mode: Mode | str = Mode.TIE_ROBUST, robot: Model | None = None
    ) -> None:
        self.human, self.oracle, self.mode = human, oracle, Mode(mode)
        # M^R, for its regrets: a plan that is not optimal there (another executor's) is
        # judged per docs/semantics.md; without it every plan is taken to be optimal in M^R.
        self.robot = robot
        self.changes: set[Change] = set()  # everything it knows now
        self.told: set[Change] = set()  # what explanations told it
        self.model = human
        self.plan_id: str | None = None
        self.prefix: tuple[Step, ...] = ()
        self.steps: tuple[Step, ...] = ()
        self.retired: set[str] = set()
        self.offered: dict[str, tuple[tuple[Step, ...], tuple[Step, ...]]] = {}
        self.held: dict[tuple[str, int], tuple[tuple[Change, ...], Any]] = {}
        self.heard: set[tuple[str, int]] = set()
        self.tally = Tally()
        self._judge: Judge | None = None

    @property
    def features(self) -> int:
        return len(self.told)

    def offer(self, plan_id: str, prefix: Sequence[Step], steps: Sequence[Step]) -> None:
        """Take in a plan; it becomes current when its first step is seen (messages may overtake)."""
        if plan_id == self.plan_id or plan_id in self.offered:
            raise DuplicateMessage(f"plan {plan_id} was received already")
        if self.is_stale(plan_id):
            raise StaleMessage(f"plan {plan_id} was replaced already")
        self.offered[plan_id] = (tuple(prefix), tuple(steps))

    def is_stale(self, plan_id: str) -> bool:
        return plan_id in self.retired or is_older(plan_id, self.plan_id)

    def knows(self, plan_id: str) -> bool:
        return plan_id == self.plan_id or plan_id in self.offered

    def switch(self, plan_id: str) -> list[Any]:
        """Make ``plan_id`` current if it is not; return the notes of explanations applied on the way.

        Explanations still held for other plans (an old plan's, or a late
        joiner's history) are taken in now: the person heard them earlier.
        """
        if self.is_stale(plan_id):
            raise StaleMessage(f"message for the old plan {plan_id}")
        if plan_id == self.plan_id:
            return []
        if plan_id not in self.offered:
            raise StaleMessage(f"message for plan {plan_id}, which was never received")
        if self.plan_id is not None:
            self.retired.add(self.plan_id)
        for old in [k for k in self.offered if k != plan_id]:
            self.retired.add(old)
            del self.offered[old]
        self.prefix, self.steps = self.offered.pop(plan_id)
        self.plan_id = plan_id
        self._judge = Judge(self.oracle, self.prefix + self.steps, self.mode, robot=self.robot)
        self.tally.plans += 1
        return self._take(lambda key: key[0] != plan_id)

    def check_plan(self, plan_id: str) -> None:
        if plan_id != self.plan_id:
            raise StaleMessage(f"message for plan {plan_id}, not the current plan {self.plan_id}")

    def receive(
        self, plan_id: str, index: int, changes: Sequence[Change], note: Any = None, late: bool = False
    ) -> None:
        """Hold one explanation until its step comes (see :meth:`due`); ``late``: sent after its step started."""
        key = (plan_id, index)
        if self.is_stale(plan_id):
            raise StaleMessage(f"explanation for the old plan {plan_id}")
        if key in self.heard or key in self.held:
            raise DuplicateMessage(f"explanation for step {index} of plan {plan_id} received already")
        try:
            apply_changes(self.model, changes)
        except ModelError as err:
            raise MessageError(f"explanation cannot apply to the human model: {err}") from None
        self.held[key] = (tuple(changes), note)
        self.tally.late += int(late)

    def due(self, plan_id: str, index: int) -> list[Any]:
        """Apply the held explanations of this plan up to step ``index``; return their notes in order.

        Explanations are taken in at their step, not on arrival: a backlog on
        one topic must not let the person hear e_k before seeing step k-1.
        """
        self.check_plan(plan_id)
        return self._take(lambda key: key[0] == plan_id and key[1] <= index)

    def _take(self, which: Callable[[tuple[str, int]], bool]) -> list[Any]:
        notes = []
        for key in sorted(k for k in self.held if which(k)):
            changes, note = self.held.pop(key)
            self._apply(changes)
            self.told.update(changes)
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

    def has_received(self, plan_id: str, index: int) -> bool:
        return (plan_id, index) in self.held or (plan_id, index) in self.heard

    def step(self, index: int) -> Step | None:
        return self.steps[index] if index < len(self.steps) else None

    def judge(self, plan_id: str, index: int) -> bool:
        """Return whether step ``index`` is explicable now; count it (and any surprise)."""
        self.check_plan(plan_id)
        if not 0 <= index <= len(self.steps) or self._judge is None:
            raise MessageError(f"step {index} is not in plan {plan_id}")
        k = len(self.prefix) + index
        ok = self._judge.explicable(self.model, k)
        if index < len(self.steps):
            self.tally.steps += 1
        if not ok:
            self.tally.surprised_at.append(dict(step_json(index, self.step(index)), plan_id=plan_id))
        return ok

    def predict(self, plan_id: str, index: int) -> float:
        """Return share_k for step ``index``: how much of the robot's rest the human predicts now (counted).

        Called after :meth:`judge` with the same model (README: "The human-study measure").
        """
        self.check_plan(plan_id)
        if self._judge is None or not 0 <= index < len(self.steps):
            raise MessageError(f"step {index} is not an action of plan {plan_id}")
        k = len(self.prefix) + index
        rest = self._judge.plan[k:]
        state = self._judge.states(self.model)[k]
        value = share(rest, predicted_plan(self.oracle, self.model, state, rest, self.mode is Mode.PLAN))
        self.tally.shares.append(round(value, 3))
        return value

    def could_not_predict(self) -> None:
        self.tally.shares.append(None)

    def summary(self) -> dict[str, Any]:
        t = self.tally
        return {
            "kind": "summary",
            "plan_id": self.plan_id or "none",
            "steps": t.steps,
            "explanations": t.explanations,
            "features": self.features,
            "surprises": len(t.surprised_at),
            "surprised_at": [{k: v for k, v in s.items() if k != "plan_id"} for s in t.surprised_at],
            "plans": t.plans,
            **({"late": t.late} if t.late else {}),
            "predicted_share": overall(t.shares),
            "predicted_shares": list(t.shares)[-10000:],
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
