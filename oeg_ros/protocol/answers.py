"""Answers to the person's questions about one step, from what the explainer knows (no ROS).

The person asks on ``/human/question`` (``{plan_id, step, kind, foil}``;
docs/questions.md) and the explainer answers on ``/explanation`` with
``"kind": "answer"``, so consumers of sub-explanations can tell the two
apart (:func:`oeg_ros.protocol.messages.is_answer`). The reasoning is
:mod:`oeg_ros.core.questions`; this module reads the session for it.

* ``why``: what the step is for (its causal links in M^R), and what was
  (or will be) said before it: the changes that made it explicable, that it
  is what the person would have done too, or that it will need nothing.
* ``what_next``: the steps from there, each with whether it will be
  explained, as far as the explainer's scan has decided it.
* ``why_not``: the contrastive verdict on the foil, proved by the planner
  (:func:`prepare` reads the session, :meth:`Prepared.run` does the planner
  work outside the session's lock, :func:`record` tells the session what the
  answer told). Without a foil, the actions the person's model thinks
  possible there (the display's menu).

``why`` and ``what_next`` never call a planner, so they never delay the
robot; the explainer runs ``why_not`` on a thread of its own.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from oeg_ros.core import question_words as words
from oeg_ros.core import questions
from oeg_ros.core.errors import PlanError
from oeg_ros.core.features import Change, apply_changes, is_vacuous
from oeg_ros.core.model import Step, check_steps, forced_states
from oeg_ros.core.narration import Narrator
from oeg_ros.protocol.messages import MessageError, changes_json, step_json
from oeg_ros.protocol.schedule import Schedule
from oeg_ros.protocol.session import Session

QUESTION_BUDGET_S = 30.0
"""Default planner time one why-not answer may take; past it the answer is "not sure"."""


class Kind(str, Enum):
    WHY = "why"
    WHY_NOT = "why_not"
    WHAT_NEXT = "what_next"


class About(str, Enum):
    EXPLAINED = "explained"
    EXPECTED = "expected"
    TO_EXPLAIN = "to_explain"
    NOT_EXPLAINED = "not_explained"
    UNKNOWN = "unknown"


@dataclass(frozen=True)
class Question:
    """One question of /human/question (a question without ``kind`` is "Why?")."""

    plan_id: str
    step: int
    kind: Kind = Kind.WHY
    foil: Step | None = None

    @classmethod
    def from_payload(cls, payload: Mapping[str, Any]) -> Question:
        kind = Kind(payload.get("kind", "why"))
        foil = payload.get("foil")
        if foil is not None and kind is not Kind.WHY_NOT:
            raise MessageError(f"a {kind.value} question names no foil (only why_not does)")
        step = None if foil is None else Step(str(foil["action"]), tuple(str(a) for a in foil["args"]))
        return cls(str(payload["plan_id"]), int(payload["step"]), kind, step)

    @property
    def needs_planner(self) -> bool:
        return self.kind is Kind.WHY_NOT and self.foil is not None


@dataclass(frozen=True)
class Answer:
    plan_id: str
    index: int
    step: Step | None
    about: About | str  # why: About; why_not: the verdict, "not_sure" or "options"; what_next: "next"
    changes: tuple[Change, ...]
    sentence: str
    strategy: str
    question: Kind = Kind.WHY
    result: Mapping[str, Any] = field(default_factory=dict, compare=False)
    told: tuple[Change, ...] = ()

    def payload(self) -> dict[str, Any]:
        out = {
            "kind": "answer",
            "plan_id": self.plan_id,
            "step": step_json(self.index, self.step),
            "changes": changes_json(self.changes),
            "sentence": self.sentence,
            "strategy": self.strategy,
            "answer": self.about.value if isinstance(self.about, About) else self.about,
            "question": self.question.value,
        }
        if self.result:
            out["result"] = dict(self.result)
        if self.told:
            out["told"] = changes_json(self.told)
        return out


def answer(state: Session, plan_id: str, index: int) -> Answer:
    """Answer "Why step ``index``?" for the current plan; MessageError for a step it does not have."""
    return ask(state, Question(plan_id, index))


def ask(state: Session, q: Question) -> Answer:
    """Answer a question that needs no planner (why, what_next, why_not without a foil) at once."""
    if q.needs_planner:
        raise ValueError("a why-not question with a foil runs through prepare() and Prepared.run()")
    # The explainer's scan thread advances the schedule: read one consistent state of it.
    with state.reading():
        _check(state, q)
        if q.kind is Kind.WHAT_NEXT:
            return _what_next(state, q.plan_id, q.step)
        if q.kind is Kind.WHY_NOT:
            return _options(state, q.plan_id, q.step)
        return _why(state, q.plan_id, q.step)


def _check(state: Session, q: Question) -> None:
    state.check_plan(q.plan_id)
    n = len(state.steps)
    if q.step > n:
        raise MessageError(f"question about step {q.step}, beyond the end of plan {q.plan_id} ({n} steps)")


def _why(state: Session, plan_id: str, index: int) -> Answer:
    n = len(state.steps)
    step = state.steps[index] if index < n else None
    plan = state.prefix + state.steps
    offset = len(state.prefix)
    what = words.doing(state.narrator, step)
    reason = questions.why(state.robot, plan, offset + index)
    purpose = words.purpose(state.narrator, plan, reason.chain, reason.links, offset + index)
    said = state.given.get(index)
    changes: tuple[Change, ...] = tuple(said.changes) if said is not None else state.earlier.get(index, ())

    def answered(about: About, changes: tuple[Change, ...], text: str) -> Answer:
        result = questions.Why(offset + index, reason.links, reason.chain, changes).to_json(offset)
        return Answer(plan_id, index, step, about, changes, f"Why {what}? {purpose} {text}", state.strategy,
                      Kind.WHY, result)

    if state.strategy == "none":
        return answered(About.UNKNOWN, (), "I am not explaining this plan, so I cannot say whether it needed more.")
    if index in state.cleared:
        if changes:
            because = state.narrator.sentence(changes, step, plan)
            return answered(About.EXPLAINED, changes, f"I told you before it: {words.tail(because)}")
        return answered(About.EXPECTED, (), "It is what you would have done too: with what you knew "
                        "by then, it was a step of a best plan, so it needed no explanation.")
    planned = _planned(state.schedule, index)
    if planned is None:
        return answered(About.UNKNOWN, (), "I have not worked out yet whether it needs an explanation; I will "
                        "explain it before it runs if it does.")
    coming = tuple(c for c in planned if c not in state.known)
    if coming:
        text = state.narrator.sentence(coming, step, plan)
        return answered(About.TO_EXPLAIN, coming, f"Just before it I will tell you: {words.tail(text)}")
    return answered(About.NOT_EXPLAINED, (), "It will need no explanation: with what I will have "
                    "told you by then, it is what you would do too.")


def _explained(state: Session, index: int) -> bool | None:
    """Tell whether step ``index`` was or will be explained (None: the scan has not decided it yet)."""
    if state.strategy == "none":
        return False
    if index in state.cleared:
        return index in state.given or bool(state.earlier.get(index))
    planned = _planned(state.schedule, index)
    return None if planned is None else any(c not in state.known for c in planned)


def _what_next(state: Session, plan_id: str, index: int) -> Answer:
    n, offset = len(state.steps), len(state.prefix)
    plan = state.prefix + state.steps
    upcoming = tuple((offset + j, _explained(state, j)) for j in range(index, n + 1))
    texts = [words.doing(state.narrator, plan[j] if j < len(plan) else None) for j, _ in upcoming]
    result = questions.WhatNext(offset + index, upcoming).to_json(texts, offset)
    sentence = words.what_next(state.narrator, plan, upcoming)
    step = state.steps[index] if index < n else None
    return Answer(plan_id, index, step, "next", (), sentence, state.strategy, Kind.WHAT_NEXT, result)


def told_before(state: Session, index: int) -> frozenset[Change]:
    """E before step ``index`` (docs/semantics.md "Questions"): what is known, less what was said after it,
    plus what is due up to it (e_index included: it is said just before the step)."""
    after = {c for j, e in state.given.items() if j > index for c in e.changes}
    after |= {c for j, cs in state.earlier.items() if j > index for c in cs}
    due = state.schedule.told_between(0, index + 1)
    return frozenset((set(state.known) - after) | due)


def _options(state: Session, plan_id: str, index: int) -> Answer:
    """List the foils the person's model, M^H + E, thinks possible before step ``index`` (the display's menu)."""
    plan = state.prefix + state.steps
    t = len(state.prefix) + index
    model = apply_changes(state.human, told_before(state, index))
    step = state.steps[index] if index < len(state.steps) else None
    foils = [f for f in questions.applicable_steps(model, forced_states(model, plan)[t]) if f != step]
    result = {"kind": "why_not", "step": index,
              "options": [{"action": f.action, "args": list(f.args), "text": state.narrator.action_phrase(f)}
                          for f in foils]}
    sentence = words.options(state.narrator, step, foils)
    return Answer(plan_id, index, step, "options", (), sentence, state.strategy, Kind.WHY_NOT, result)


@dataclass
class Prepared:
    """A why-not question with what it needs from the session, read at once under its lock."""

    question: Question
    step: Step | None
    strategy: str
    contrast: questions.Contrast
    told: frozenset[Change]
    offset: int
    narrator: Narrator
    unit: bool

    def run(self) -> Answer:
        """Do the planner work (outside the session's lock: the scan and the clearances go on meanwhile)."""
        q = self.question
        assert q.foil is not None
        found = self.contrast.ask(self.offset + q.step, q.foil, self.told)
        sentence = words.why_not(self.narrator, self.contrast.plan, found, self.unit)
        about = found.verdict.value if found.verdict is not None and found.status is questions.Status.ANSWERED \
            else "not_sure"
        return Answer(q.plan_id, q.step, self.step, about, found.changes, sentence, self.strategy, Kind.WHY_NOT,
                      found.to_json(self.offset), found.changes)


def prepare(state: Session, q: Question, budget_s: float = QUESTION_BUDGET_S) -> Prepared:
    """Read what a why-not question needs; MessageError for a plan, step or foil the session does not have."""
    assert q.foil is not None
    with state.reading():
        _check(state, q)
        try:
            check_steps(state.robot, [q.foil])
        except PlanError as err:
            raise MessageError(f"why_not foil {q.foil.text()}: {err.reason}") from None
        robot, human = state.robot, state.human
        relevant = [c for c in sorted(state.delta, key=lambda c: c.key) if not is_vacuous(c, robot, human)]
        plan = state.prefix + state.steps
        contrast = questions.Contrast(robot, human, plan, state.oracle, relevant, questions.budget(budget_s))
        step = state.steps[q.step] if q.step < len(state.steps) else None
        return Prepared(q, step, state.strategy, contrast, told_before(state, q.step), len(state.prefix),
                        state.narrator, not robot.has_costs)


def record(state: Session, a: Answer) -> list[Change]:
    """Note as told what an answer said (a why-not's differences); return those that were news."""
    return state.tell(a.told) if a.told else []


def _planned(schedule: Schedule, index: int) -> tuple[Change, ...] | None:
    """Return what is scheduled before step ``index``, or None when the scan has not decided it yet."""
    if not schedule.decided(index):
        return None
    part = schedule.at(index)
    return tuple(part.changes) if part is not None else ()
