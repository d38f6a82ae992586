"""Answers to the person's "Why?" about one step, from what the explainer knows (no ROS).

The person may ask about any step of the current plan (``/human/question``,
``{plan_id, step}``); the explainer answers on ``/explanation`` with
``"kind": "answer"``, so consumers of sub-explanations can tell the two
apart (:func:`oeg_ros.protocol.messages.is_answer`):

* a step explained before it ran: the changes that made it explicable;
* a step that ran without an explanation: it is what the person would have
  done too (with what they had been told by then);
* a step still to come: what will be said just before it, or that it will
  need nothing.

Answering never calls a planner: it reads the explanations given and the
schedule as far as the explainer's scan has decided it (a step not decided
yet is answered "unknown"), so a question never delays the robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

from oeg_ros.core.features import Change
from oeg_ros.core.model import Step
from oeg_ros.protocol.messages import MessageError, changes_json, step_json
from oeg_ros.protocol.schedule import Schedule
from oeg_ros.protocol.session import Session


class About(str, Enum):
    EXPLAINED = "explained"
    EXPECTED = "expected"
    TO_EXPLAIN = "to_explain"
    NOT_EXPLAINED = "not_explained"
    UNKNOWN = "unknown"


@dataclass(frozen=True)
class Answer:
    plan_id: str
    index: int
    step: Step | None
    about: About
    changes: tuple[Change, ...]
    sentence: str
    strategy: str

    def payload(self) -> dict[str, Any]:
        return {
            "kind": "answer",
            "plan_id": self.plan_id,
            "step": step_json(self.index, self.step),
            "changes": changes_json(self.changes),
            "sentence": self.sentence,
            "strategy": self.strategy,
            "answer": self.about.value,
        }


def answer(state: Session, plan_id: str, index: int) -> Answer:
    """Answer "Why step ``index``?" for the current plan; MessageError for a step it does not have."""
    # The explainer's scan thread advances the schedule: read one consistent state of it.
    with state.reading():
        return _answer(state, plan_id, index)


def _answer(state: Session, plan_id: str, index: int) -> Answer:
    state.check_plan(plan_id)
    n = len(state.steps)
    if index > n:
        raise MessageError(f"question about step {index}, beyond the end of plan {plan_id} ({n} steps)")
    step = state.steps[index] if index < n else None
    plan = state.prefix + state.steps
    what = "report that I am done" if step is None else state.narrator.action_phrase(step)
    said = state.given.get(index)
    changes: tuple[Change, ...] = tuple(said.changes) if said is not None else state.earlier.get(index, ())

    def answered(about: About, changes: tuple[Change, ...], text: str) -> Answer:
        return Answer(plan_id, index, step, about, changes, text, state.strategy)

    if state.strategy == "none":
        return answered(About.UNKNOWN, (), f"Why {what}? I am not explaining this plan, so I cannot say.")
    if index in state.cleared:
        if changes:
            because = state.narrator.sentence(changes, step, plan)
            return answered(About.EXPLAINED, changes, f"Why {what}? I told you before it: {_tail(because)}")
        return answered(About.EXPECTED, (), f"Why {what}? It is what you would have done too: with what you knew "
                        "by then, it was a step of a best plan, so it needed no explanation.")
    planned = _planned(state.schedule, index)
    if planned is None:
        return answered(About.UNKNOWN, (), f"Why {what}? I have not worked that out yet; I will explain it "
                        "before it runs if it needs it.")
    coming = tuple(c for c in planned if c not in state.known)
    if coming:
        text = state.narrator.sentence(coming, step, plan)
        return answered(About.TO_EXPLAIN, coming, f"Why {what}? Just before it I will tell you: {_tail(text)}")
    return answered(About.NOT_EXPLAINED, (), f"Why {what}? It will need no explanation: with what I will have "
                    "told you by then, it is what you would do too.")


def _planned(schedule: Schedule, index: int) -> tuple[Change, ...] | None:
    """Return what is scheduled before step ``index``, or None when the scan has not decided it yet."""
    if not schedule.decided(index):
        return None
    part = schedule.at(index)
    return tuple(part.changes) if part is not None else ()


def _tail(sentence: str) -> str:
    """Drop the sentence's "Before I ...:" lead: the question already names the step."""
    return sentence.split(": ", 1)[1] if ": " in sentence else sentence
