"""Answers to "Why?" questions, from the explainer's session (no ROS; a search planner stands in)."""

from __future__ import annotations

from typing import Any

import pytest
from test_ros_session import BASE, PLAN, pair, session  # noqa: F401 - pair is a fixture

from oeg_ros.core.model import Step
from oeg_ros.protocol import messages
from oeg_ros.protocol.answers import About, Kind, Question, answer, ask, prepare, record
from oeg_ros.protocol.receipts import Receipts
from oeg_ros.protocol.session import Session


def cleared(pair: tuple[Any, Any], upto: int) -> Session:  # noqa: F811
    """Return an oeg session on the tiny plan whose steps 0..upto-1 are cleared."""
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    for k in range(upto):
        s.clear("run-1", k)
    return s


def test_past_step_answer_gives_the_changes_that_made_it_explicable(pair: tuple[Any, Any]) -> None:  # noqa: F811
    a = answer(cleared(pair, 5), "run-1", 3)
    assert a.about is About.EXPLAINED and a.changes == (BASE,)
    assert a.sentence.startswith("Why move rover0 from w1 to w0? I do it so that ")
    assert "I told you before it: I can only communicate w1 at w0 when w0 is a base." in a.sentence
    payload = a.payload()
    messages.validate("explanation", payload)
    assert messages.is_answer(payload) and payload["step"]["index"] == 3


def test_step_that_needed_nothing_is_what_the_human_would_do_too(pair: tuple[Any, Any]) -> None:  # noqa: F811
    a = answer(cleared(pair, 3), "run-1", 1)
    assert a.about is About.EXPECTED and a.changes == ()
    assert "what you would have done too" in a.sentence


def test_future_step_answer_says_what_will_be_said_then(pair: tuple[Any, Any]) -> None:  # noqa: F811
    s = cleared(pair, 1)
    while s.has_work():  # let the explainer's scan decide the rest of the plan
        s.work()
    ahead = answer(s, "run-1", 3)
    assert ahead.about is About.TO_EXPLAIN and ahead.changes == (BASE,)
    assert "Just before it I will tell you" in ahead.sentence
    calm = answer(s, "run-1", 2)
    assert calm.about is About.NOT_EXPLAINED and "no explanation" in calm.sentence
    # Asking changes nothing: step 3 is still explained when it comes, with the same changes.
    assert s.clear("run-1", 1).explanation is None and s.clear("run-1", 2).explanation is None
    later = s.clear("run-1", 3).explanation
    assert later is not None and later.changes == ahead.changes


def test_question_about_an_unknown_plan_or_step_is_refused(pair: tuple[Any, Any]) -> None:  # noqa: F811
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    with pytest.raises(messages.StaleMessage):
        answer(s, "run-0", 1)
    with pytest.raises(messages.MessageError, match="beyond the end"):
        answer(s, "run-1", 99)


def test_answer_payload_is_not_mistaken_for_an_explanation() -> None:
    with pytest.raises(messages.MessageError):
        messages.validate("explanation", {"kind": "answer", "plan_id": "r-1", "step": {"index": 0, "action": None,
                                          "args": []}, "changes": [], "sentence": "x", "strategy": "oeg",
                                          "minimal": True})
    messages.validate("human_question", {"plan_id": "r-1", "step": 2})
    with pytest.raises(messages.MessageError):
        messages.validate("human_question", {"plan_id": "r-1", "step": -1})


def test_without_explanations_the_explainer_does_not_claim_a_step_was_expected(pair: tuple[Any, Any]) -> None:  # noqa: F811
    s = session(pair, strategy="none")
    s.start_plan("run-1", (), PLAN)
    s.clear("run-1", 0)
    assert answer(s, "run-1", 0).about is About.UNKNOWN and answer(s, "run-1", 3).about is About.UNKNOWN


def test_future_step_the_scan_has_not_decided_yet_is_unknown(pair: tuple[Any, Any]) -> None:  # noqa: F811
    s = cleared(pair, 1)  # the anytime scan has decided steps 0..1 only: no planner call to answer
    assert not s.schedule.decided(3)
    a = answer(s, "run-1", 3)
    assert a.about is About.UNKNOWN and "not worked out yet" in a.sentence


def test_why_says_what_the_step_is_for_with_its_causal_links(pair: tuple[Any, Any]) -> None:  # noqa: F811
    a = answer(cleared(pair, 2), "run-1", 1)  # move to w1: at w1 is what take_image and communicate need there
    assert a.result["enables"] == [{"atom": "(at rover0 w1)", "step": 2}, {"atom": "(at rover0 w1)", "step": 3}]
    assert "which I need to take image with rover0 and cam0 at w1" in a.sentence and "one of my goals" in a.sentence
    payload = a.payload()
    messages.validate("explanation", payload)
    assert payload["question"] == "why" and payload["result"]["kind"] == "why"


def test_what_next_lists_the_coming_steps_with_which_will_be_explained(pair: tuple[Any, Any]) -> None:  # noqa: F811
    s = cleared(pair, 1)
    early = ask(s, Question("run-1", 1, Kind.WHAT_NEXT))
    assert [st["explained"] for st in early.result["steps"]][-1] is None, "steps not decided yet are not claimed"
    while s.has_work():
        s.work()
    a = ask(s, Question("run-1", 1, Kind.WHAT_NEXT))
    assert [(st["index"], st["explained"]) for st in a.result["steps"]] == [
        (1, False), (2, False), (3, True), (4, False), (5, False)]
    assert a.sentence.startswith("What next? I will move rover0 from w0 to w1, then ")
    assert "1 of them will come with an explanation" in a.sentence
    messages.validate("explanation", a.payload())


def test_why_not_tells_the_difference_that_makes_the_foil_impossible_and_records_it(
        pair: tuple[Any, Any]) -> None:  # noqa: F811
    s = cleared(pair, 1)  # the person knows calibrating matters, not that sending needs the base
    foil = Step("communicate", ("rover0", "w1", "w1"))
    menu = ask(s, Question("run-1", 3, Kind.WHY_NOT))
    assert {"action": "communicate", "args": ["rover0", "w1", "w1"], "text": "communicate w1 with rover0 at w1"} \
        in menu.result["options"]
    assert {"action": "move", "args": ["rover0", "w1", "w0"]} not in menu.result["options"], "the step itself"
    messages.validate("explanation", menu.payload())
    a = prepare(s, Question("run-1", 3, Kind.WHY_NOT, foil)).run()
    assert a.about == "impossible" and a.told == (BASE,) and a.result["unmet"] == ["(base w1)"]
    assert a.sentence == ("Why not communicate w1 with rover0 at w1? I cannot do that then, because it is not true "
                          "that w1 is a base. You may think I can, but I can only communicate w1 at w1 when w1 is a "
                          "base.")
    payload = a.payload()
    messages.validate("explanation", payload)
    assert payload["question"] == "why_not" and payload["told"] == [BASE.to_json()]
    assert record(s, a) == [BASE] and BASE in s.known
    while s.has_work():
        s.work()
    assert [s.clear("run-1", k).explanation for k in (1, 2, 3)] == [None, None, None], "told once, not again"


def test_explainer_restarted_after_a_why_not_keeps_what_it_told_from_the_executor_record(
        pair: tuple[Any, Any]) -> None:  # noqa: F811
    s = cleared(pair, 1)
    a = prepare(s, Question("run-1", 3, Kind.WHY_NOT, Step("communicate", ("rover0", "w1", "w1")))).run()
    assert record(s, a) == [BASE]
    receipts = Receipts()  # what the executor keeps: step 0's explanation, and the answer's told
    receipts.new_plan("run-1", len(PLAN))
    receipts.reach(1)
    receipts.add("run-1", 0, messages.changes_json(s.given[0].changes))
    receipts.tell("run-1", 3, a.payload()["told"])
    again = session(pair)  # the restarted explainer, from the next PENDING's record
    again.start_plan("run-1", (), PLAN)
    again.sync("run-1", 1, receipts.record())
    assert BASE in again.known and again.remaining() == []
    said = {k: again.clear("run-1", k) for k in range(1, len(PLAN) + 1)}
    assert [c.explanation for c in said.values()] == [None] * len(PLAN), "told by the answer: not again"
    assert said[3].status_payload()["changes"] == [], "an answer is no explanation of the step it was about"


def test_why_not_past_its_budget_is_not_sure(pair: tuple[Any, Any]) -> None:  # noqa: F811
    s = cleared(pair, 1)
    a = prepare(s, Question("run-1", 3, Kind.WHY_NOT, Step("calibrate", ("rover0", "cam0", "w1"))), 0.0).run()
    assert a.about == "not_sure" and "I am not sure" in a.sentence and a.told == ()
    messages.validate("explanation", a.payload())


def test_questions_are_parsed_with_why_as_the_default_and_a_bad_foil_is_refused(pair: tuple[Any, Any]) -> None:  # noqa: F811
    assert Question.from_payload({"plan_id": "run-1", "step": 2}) == Question("run-1", 2, Kind.WHY)
    with pytest.raises(messages.MessageError, match="names no foil"):
        Question.from_payload({"plan_id": "run-1", "step": 2, "kind": "why",
                               "foil": {"action": "move", "args": []}})
    messages.validate("human_question", {"plan_id": "r-1", "step": 2, "kind": "why_not",
                                         "foil": {"action": "move", "args": ["rover0", "w0", "w1"]}})
    s = cleared(pair, 1)
    with pytest.raises(messages.MessageError, match="why_not foil \\(fly rover0\\): unknown action 'fly'"):
        prepare(s, Question("run-1", 3, Kind.WHY_NOT, Step("fly", ("rover0",))))
