"""Telling what the executor did: PlanSys2's trace and failure reports become sentences, once each, in time."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_ros_support import write_tiny

from oeg_ros import api
from oeg_ros.core.model import Step
from oeg_ros.core.narration import Narrator, Phrases
from oeg_ros.human.display_state import DisplayState, speech_key
from oeg_ros.protocol import messages
from oeg_ros.protocol.event_words import EventWords
from oeg_ros.protocol.events import NS, EventType, Told, TraceEvent, TraceFollower, step_of, trace_event
from oeg_ros.recording import transcript

T0 = 1_000 * NS  # the follower starts here; the executor's events come after, unless history
IMAGE = "(take_image rover0 cam0 w1):2000"
MOVE = "(move rover0 w0 w1):1000"
TAKE = Step("take_image", ("rover0", "cam0", "w1"))
MOVE_STEP = Step("move", ("rover0", "w0", "w1"))
BACK = Step("move", ("rover0", "w1", "w0"))
PHRASES = Phrases({"take_image": "take the image with {?c}", "move": "drive from {?x} to {?y}"},
                  {"calibrated": "{0} is calibrated"})


@pytest.fixture
def words(tmp_path: Path) -> EventWords:
    files = write_tiny(tmp_path)
    robot = api.load_pair(files["robot_domain"], files["robot_problem"])[0]
    return EventWords(Narrator(robot, PHRASES))


def plan_of(plan_id: str = "plansys2-1"):  # type: ignore[no-untyped-def]
    where = {MOVE: (plan_id, 1, MOVE_STEP), IMAGE: (plan_id, 2, TAKE)}
    return where.get


def follower(words: EventWords, started: int = T0, plan_id: str = "plansys2-1") -> TraceFollower:
    f = TraceFollower(words, plan_of(plan_id), started, wait_s=2.0, shift_s=1.0, trace_wait_s=2.0)
    f.new_plan(plan_id, None, ())
    return f


def ev(kind: EventType, seq: int, t: float, action: str = "", detail: str = "", shift: float = 0.0) -> TraceEvent:
    return trace_event(int(kind), seq, T0 + int(t * NS), action=action, detail=detail, shift=shift)


def at(t: float) -> int:
    return T0 + int(t * NS)


def test_a_failure_is_told_with_its_reason_in_the_words_of_the_explanations(words: EventWords) -> None:
    f = follower(words)
    told = f.take(ev(EventType.FAILURE, 5, 3.0, IMAGE, "(calibrated cam0)"), at(3.1))
    assert [t.sentence for t in told] == ["I could not take the image with cam0: cam0 is not calibrated."]
    assert (told[0].event, told[0].plan_id, told[0].index, told[0].step, told[0].sequence) == \
        ("failure", "plansys2-1", 2, TAKE, 5)
    # A detail that names no fact is said as it is; "(not fact)" unmet means the fact holds.
    assert words.failure(TAKE, "its performer gave up") == \
        "I could not take the image with cam0: its performer gave up."
    assert words.failure(TAKE, "(not (calibrated cam0))") == "I could not take the image with cam0: cam0 is calibrated."


def test_the_plan_s_own_events_and_an_action_s_progress_are_not_told(words: EventWords) -> None:
    f = follower(words)
    quiet = [ev(EventType.PLAN_START, 1, 0.0, detail="each action as soon as it can, 2 actions, STNBTBuilder"),
             ev(EventType.PERFORM, 2, 0.1, MOVE, "move_performer"), ev(EventType.START, 3, 0.2, MOVE),
             ev(EventType.END, 4, 1.0, MOVE), ev(EventType.WAIT, 5, 1.0, IMAGE, "the end of " + MOVE),
             ev(EventType.START, 6, 1.5, IMAGE), ev(EventType.SHIFT, 7, 1.5, detail="a little", shift=0.5),
             ev(EventType.PLAN_END, 8, 3.0, detail="succeeded")]
    for e in quiet:
        assert f.take(e, e.stamp_ns) == [], e.type.name
    assert f.poll(at(30.0)) == []  # the short wait ended before it was worth telling


def test_a_long_wait_is_told_once_with_what_it_waits_for(words: EventWords) -> None:
    f = follower(words)
    assert f.take(ev(EventType.WAIT, 5, 1.0, IMAGE, "its at start requirements: (calibrated cam0)"), at(1.0)) == []
    assert f.poll(at(2.5)) == []
    told = f.poll(at(3.5))
    assert [t.sentence for t in told] == [
        "I am waiting to take the image with cam0 until cam0 is calibrated, 2.5 seconds so far."]
    assert (told[0].event, told[0].index, told[0].sequence) == ("wait", 2, 5)
    assert f.poll(at(9.0)) == [] and f.take(ev(EventType.START, 6, 9.0, IMAGE), at(9.0)) == []


def test_a_shift_a_violation_and_a_replan_are_told_with_why_and_what_changes(words: EventWords) -> None:
    f = follower(words)
    shift = f.take(ev(EventType.SHIFT, 7, 4.0, detail=f"{IMAGE} started 3.0 s late", shift=3.0), at(4.0))
    assert [t.sentence for t in shift] == [
        "The rest of my plan runs 3 seconds later than planned: take the image with cam0 started 3.0 s late."]
    violation = f.take(ev(EventType.VIOLATION, 8, 5.0, detail="(calibrated cam0)"), at(5.0))
    assert [t.event for t in violation] == ["violation"] and "cam0 is calibrated" in violation[0].sentence
    # REPLAN comes first; what it changes is told when the new plan is known.
    assert f.take(ev(EventType.REPLAN, 9, 6.0, detail="going on: none; dropped: none"), at(6.0)) == []
    told = f.new_plan("plansys2-2", (TAKE, BACK), (MOVE_STEP, TAKE, BACK))
    assert [t.sentence for t in told] == ["I have a new plan: I will now drive from w0 to w1."]
    assert (told[0].event, told[0].plan_id, told[0].sequence) == ("replan", "plansys2-2", 9)
    assert words.replan((TAKE, BACK), (BACK,)) == "I have a new plan: I will no longer take the image with cam0."


def test_after_a_failure_the_new_plan_says_it_replaces_the_failed_action(words: EventWords) -> None:
    f = follower(words)
    f.take(ev(EventType.FAILURE, 5, 3.0, IMAGE, "its performer gave up"), at(3.0))
    f.take(ev(EventType.PLAN_END, 6, 3.0, detail="failed"), at(3.0))
    f.take(ev(EventType.PLAN_START, 7, 4.0, detail="each action as soon as it can"), at(4.0))
    told = f.new_plan("plansys2-2", (TAKE, BACK), (TAKE, BACK))
    assert [(t.sentence, t.sequence) for t in told] == [
        ("I have a new plan because I could not take the image with cam0: I will take the image with cam0 again "
         "and go on as planned.", 7)]
    assert words.replan((TAKE, BACK), (BACK, TAKE)) == ("I have a new plan: I will do the same steps in another "
                                                         "order, first drive from w1 to w0 and then take the image "
                                                         "with cam0.")


def test_without_a_trace_a_failure_is_told_from_action_execution_info_at_once(words: EventWords) -> None:
    f = follower(words)
    told = f.report_failed("plansys2-1", 2, TAKE, "injected failure", at(1.0))
    assert [(t.sentence, t.sequence) for t in told] == [("I could not take the image with cam0: injected failure.",
                                                          None)]
    assert f.report_failed("plansys2-1", 2, TAKE, "injected failure", at(1.1)) == []  # the 1 Hz repeat
    # The replan needs no trace: the new plan against what was left of the old one.
    assert [t.event for t in f.new_plan("plansys2-2", (TAKE,), (TAKE,))] == ["replan"]


def test_a_failure_reported_on_both_topics_is_told_once_in_whichever_order(words: EventWords) -> None:
    f = follower(words)
    f.take(ev(EventType.PLAN_START, 1, 0.0), at(0.0))  # the trace is there
    # action_execution_info first: it waits for the trace's reason.
    assert f.report_failed("plansys2-1", 2, TAKE, "failed", at(3.0)) == []
    told = f.take(ev(EventType.FAILURE, 5, 3.0, IMAGE, "(calibrated cam0)"), at(3.5))
    assert [t.sentence for t in told] == ["I could not take the image with cam0: cam0 is not calibrated."]
    assert f.poll(at(10.0)) == []
    # The trace first: the report that follows adds nothing.
    assert [t.event for t in f.take(ev(EventType.FAILURE, 6, 4.0, MOVE, "blocked"), at(4.0))] == ["failure"]
    assert f.report_failed("plansys2-1", 1, MOVE_STEP, "failed", at(4.2)) == []
    # The trace never says it: the report is told after trace_wait_s.
    other = TraceFollower(words, lambda _: None, T0)
    other.take(ev(EventType.PLAN_START, 1, 0.0), at(0.0))
    assert other.report_failed("plansys2-1", 0, BACK, "the performer died", at(1.0)) == []
    assert [t.sentence for t in other.poll(at(3.5))] == ["I could not drive from w1 to w0: the performer died."]


def test_a_wait_whose_end_arrives_before_it_is_told_with_its_true_length(words: EventWords) -> None:
    f = follower(words)
    assert f.take(ev(EventType.START, 6, 4.0, IMAGE), at(4.0)) == []
    told = f.take(ev(EventType.WAIT, 5, 1.0, IMAGE, "(calibrated cam0)"), at(4.1))
    assert [t.sentence for t in told] == [
        "I waited 3 seconds to take the image with cam0, until cam0 is calibrated."]


def test_a_restart_mid_plan_tells_nothing_twice(words: EventWords) -> None:
    first = follower(words)
    said = first.take(ev(EventType.FAILURE, 5, 3.0, IMAGE, "(calibrated cam0)"), at(3.0))
    said += first.take(ev(EventType.WAIT, 6, 4.0, MOVE, "(calibrated cam0)"), at(4.0)) + first.poll(at(7.0))
    assert [t.event for t in said] == ["failure", "wait"]
    # Started again at t=10, mid-plan: the trace (transient local) delivers its history again, in any order.
    again = follower(words, started=at(10.0))
    history = [ev(EventType.PLAN_START, 1, 0.0), ev(EventType.FAILURE, 5, 3.0, IMAGE, "(calibrated cam0)"),
               ev(EventType.WAIT, 6, 4.0, MOVE, "(calibrated cam0)"), ev(EventType.START, 7, 8.0, MOVE),
               ev(EventType.SHIFT, 8, 8.0, detail="late", shift=4.0)]
    for e in reversed(history):
        assert again.take(e, at(10.5)) == []
    assert again.poll(at(20.0)) == [] and again.before_start == len(history)
    # What comes after the start is told; an executor started again numbers from 1 again, later: news.
    assert [t.event for t in again.take(ev(EventType.SHIFT, 9, 11.0, detail="late", shift=5.0), at(11.0))] == \
        ["shift"]
    assert [t.event for t in again.take(ev(EventType.FAILURE, 5, 30.0, IMAGE, "x"), at(30.0))] == ["failure"]
    # Heard on /explanation (its writer still up): not told again, whatever delivers it once more.
    third = follower(words, started=at(0.0))
    for t in said:
        third.learn(t.payload())
    assert third.take(history[1], at(12.0)) == [] and third.take(history[2], at(12.0)) == []
    assert third.poll(at(12.0)) == []
    # Delivered long after it happened (a stalled link): not told.
    assert third.take(ev(EventType.SHIFT, 10, 13.0, detail="late", shift=9.0), at(100.0)) == []
    assert third.stale == 1


def test_told_events_fit_the_schema_and_reach_the_history_and_the_transcript(words: EventWords) -> None:
    f = follower(words)
    told = f.take(ev(EventType.FAILURE, 5, 3.0, IMAGE, "(calibrated cam0)"), at(3.0))
    told += f.take(ev(EventType.SHIFT, 6, 3.0, detail="late", shift=2.0), at(3.0))
    told.append(Told("replan", "I have a new plan: I will now drive.", "run-1", 0, MOVE_STEP, source="oeg"))
    for t in told:
        messages.validate("explanation", t.payload())
        assert messages.is_event(t.payload()) and not messages.is_answer(t.payload())
    with pytest.raises(messages.MessageError):
        messages.validate("explanation", {**told[0].payload(), "event": "start"})
    state = DisplayState()
    shown = state.ingest("/explanation", told[0].payload())
    assert [(e["type"], e["sentence"], e["index"]) for e in shown] == [("event", told[0].sentence, 2)]
    assert state.snapshot()["history"][-1]["type"] == "event" and state.explained == {}
    assert speech_key(told[0].payload()) == "plansys2-1-failure-5"
    lines = list(transcript.replay([("/explanation", t.payload()) for t in told]))
    assert lines == [transcript.event_line(t.sentence) for t in told]


def test_bad_trace_events_are_refused_with_a_reason() -> None:
    with pytest.raises(messages.MessageError, match="type 11"):
        trace_event(11, 1, 0)
    assert step_of(IMAGE) == TAKE and step_of("") is None


def test_the_oeg_executor_s_failure_and_replan_are_told_once_and_only_for_a_plan_seen_running(
        words: EventWords) -> None:
    from oeg_ros.protocol.events import OegEvents

    oeg = OegEvents(words)
    assert oeg.plan("run-1", (), (MOVE_STEP, TAKE, BACK), None) == []
    assert oeg.step("run-1", 0, MOVE_STEP, "SUCCEEDED") == []
    failed = oeg.step("run-1", 1, TAKE, "FAILED", "injected failure")
    assert [(t.sentence, t.source) for t in failed] == [("I could not take the image with cam0: injected failure.",
                                                         "oeg")]
    told = oeg.plan("run-2", (MOVE_STEP,), (TAKE, BACK), "run-1")
    assert [t.sentence for t in told] == ["I have a new plan because I could not take the image with cam0: I will "
                                          "take the image with cam0 again and go on as planned."]
    for t in failed + told:
        messages.validate("explanation", t.payload())
    # Started again: the latched /plan of run-2 tells nothing (run-1 never ran here), nor what was learned.
    again = OegEvents(words)
    for t in failed + told:
        again.learn(t.payload())
    assert again.plan("run-1", (), (MOVE_STEP, TAKE, BACK), None) == []
    assert again.plan("run-2", (MOVE_STEP,), (TAKE, BACK), "run-1") == []
    assert again.step("run-1", 1, TAKE, "FAILED", "injected failure") == []
