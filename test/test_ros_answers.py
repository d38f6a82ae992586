"""Answers to "Why?" questions, from the explainer's session (no ROS; a search planner stands in)."""

from __future__ import annotations

from typing import Any

import pytest
from test_ros_session import BASE, PLAN, pair, session  # noqa: F401 - pair is a fixture

from oeg_ros.protocol import messages
from oeg_ros.protocol.answers import About, answer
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
    assert a.sentence == ("Why move rover0 from w1 to w0? I told you before it: I can only communicate w1 at w0 when "
                          "w0 is a base.")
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
    assert a.about is About.UNKNOWN and "not worked that out yet" in a.sentence
