"""The person's view of a run, as lines of text: what ``oeg demo`` prints and ``oeg replay`` prints again.

The mock human prints these lines as it experiences the run; :func:`replay`
rebuilds the same lines from a recording of the topics alone (the verdicts
are on /human/feedback), so a recorded run reads as it was seen live.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from oeg_ros.core.model import Step
from oeg_ros.human.observer import prediction_line, summary_line
from oeg_ros.protocol.messages import is_answer, is_event, step_from_json

VERDICTS = {True: "as expected", False: "SURPRISE: not what I expected", None: "(could not judge)"}


def plan_line(plan_id: str, steps: int, plan: Mapping[str, Any]) -> str:
    why = f" (replanned: {plan['reason']})" if plan.get("reason") else ""
    return f"plan {plan_id}: {steps} steps, cost {plan.get('cost', '?')}{why}"


def note_line(note: Mapping[str, Any]) -> str:
    """One explanation as the person hears it (``note`` is the /explanation payload)."""
    if note["minimal"]:
        tag = ""
    elif note.get("reason") == "deadline":
        tag = "  [safe: the check ran out of time, not minimal]"
    else:
        tag = "  [fallback: not minimal]"
    return f"  >> {note['sentence']}{tag}"


def step_line(index: int, text: str, verdict: bool | None, pddl: str = "") -> str:
    """One executed step: its words (and, when they differ, its PDDL) and the human's verdict."""
    shown = f"{text}  {pddl}" if pddl and pddl != text else text
    return f"  {index:>3}. {shown:<48} human: {VERDICTS[verdict]}"


def step_text(plan: Mapping[str, Any], index: int, step: Step | None) -> tuple[str, str]:
    """(words, PDDL) of step ``index`` of a /plan payload; the end of the plan is "done"."""
    if step is None:
        return "done", ""
    items = plan.get("steps", ())
    said = items[index].get("text", "") if index < len(items) else ""
    return (said or step.text()), step.text()


def failed_line(index: int, message: str) -> str:
    return f"       step {index} failed: {message}"


def answer_line(sentence: str) -> str:
    """An answer to a "Why?" question, said when it arrives (it teaches the person nothing new)."""
    return f"  ?? {sentence}"


def event_line(sentence: str) -> str:
    """What the executor did (a failure, a replan, a long wait...), said when it is heard."""
    return f"  !! {sentence}"


def learned_line(n: int) -> str:
    return f"  (learned {n} change(s) elsewhere)"


def replay(events: Iterable[tuple[str, Mapping[str, Any]]]) -> Iterator[str]:
    """Yield the transcript of a recorded run from its (topic, payload) messages in arrival order.

    As the mock human does, an explanation is told when its step is
    executed (not on arrival) and a plan is introduced by its first step;
    each executed step shows the verdict the mock human published for it.
    """
    items = list(events)
    verdicts = {
        (p["plan_id"], p["step"]["index"]): p["explicable"]
        for t, p in items if t == "/human/feedback" and p["kind"] == "verdict"
    }
    # Every explanation is published before its step is cleared, so the mock
    # human has it (or waits for it) when the step runs, whichever subscriber
    # happened to see it first; a recording is read ahead for the same reason.
    notes: dict[tuple[str, int], Mapping[str, Any]] = {}
    for t, p in items:
        if t == "/explanation" and not is_answer(p) and not is_event(p):
            notes.setdefault((p["plan_id"], p["step"]["index"]), p)
    plans: dict[str, Mapping[str, Any]] = {}
    arrived: set[tuple[str, int]] = set()
    told: set[tuple[str, int]] = set()
    current: str | None = None

    def tell(keys: Iterable[tuple[str, int]]) -> Iterator[str]:
        for key in sorted(k for k in keys if k not in told):
            told.add(key)
            yield note_line(notes[key])

    for topic, p in items:
        if topic == "/plan":
            plans.setdefault(p["plan_id"], p)
        elif topic == "/explanation" and is_answer(p):
            yield answer_line(p["sentence"])
        elif topic == "/explanation" and is_event(p):
            yield event_line(p["sentence"])
        elif topic == "/explanation":
            arrived.add((p["plan_id"], p["step"]["index"]))
        elif topic == "/human_model/update":
            yield learned_line(len(p["changes"]))
        elif topic == "/human/feedback" and p["kind"] == "summary":
            yield prediction_line(dict(p))
            yield summary_line(dict(p))
        elif topic == "/plan_step" and p["status"] != "PENDING":
            plan_id, index = p["plan_id"], p["step"]["index"]
            if plan_id != current:
                current = plan_id
                plan = plans.get(plan_id, {})
                yield plan_line(plan_id, len(plan.get("steps", ())), plan)
                # What was heard for other plans is taken in when a new plan starts.
                yield from tell([k for k in arrived if k[0] != plan_id])
            if p["status"] == "EXECUTING":
                yield from tell([k for k in notes if k[0] == plan_id and k[1] <= index])
                step = step_from_json(p["step"])
                text, pddl = step_text(plans.get(plan_id, {}), index, step)
                yield step_line(index, text, verdicts.get((plan_id, index)), pddl)
            elif p["status"] == "FAILED":
                yield failed_line(index, p.get("message", ""))
