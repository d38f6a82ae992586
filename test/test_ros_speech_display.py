"""Spoken explanations (espeak-ng to WAV files) and the display's ordering guarantee, without ROS."""

from __future__ import annotations

import wave
from pathlib import Path

import pytest

from oeg_ros.core.errors import UsageError
from oeg_ros.human.display_state import HISTORY, DisplayState
from oeg_ros.human.speech import Speaker

SHORT = "Before I drive: the camera must be calibrated."
LONG = ("Before I drive from waypoint one to waypoint two: I can only take the image of objective one with camera "
        "zero when camera zero is calibrated for rover zero; after this, camera zero is no longer calibrated.")


def seconds(path: Path) -> float:
    with wave.open(str(path)) as w:
        return w.getnframes() / w.getframerate()


def test_each_explanation_becomes_a_wav_file_whose_length_grows_with_the_sentence(tmp_path: Path) -> None:
    speaker = Speaker(tmp_path / "speech", "wav")
    short, long_ = speaker.render(SHORT, "p-1-0"), speaker.render(LONG, "p-1-3")
    assert short is not None and long_ is not None and short != long_
    assert short.name == "0001-p-1-0.wav" and long_.name == "0002-p-1-3.wav"
    assert 0.5 < seconds(short) < seconds(long_)


def test_queued_sentences_are_spoken_in_the_background_in_order(tmp_path: Path) -> None:
    speaker = Speaker(tmp_path, "wav")
    for i in range(3):
        speaker.say(SHORT + " " + "And more. " * i, f"s{i}")
    speaker.close()
    assert [p.name for p in speaker.written] == ["0001-s0.wav", "0002-s1.wav", "0003-s2.wav"]
    lengths = [seconds(p) for p in speaker.written]
    assert lengths == sorted(lengths) and speaker.failures == 0


def test_bad_speech_settings_are_usage_errors(tmp_path: Path) -> None:
    with pytest.raises(UsageError, match="must be one of"):
        Speaker(tmp_path, "loud")
    with pytest.raises(UsageError, match="apt-get install espeak-ng"):
        Speaker(tmp_path, "wav", executable="no-such-espeak")


PLAN = {"plan_id": "r-1", "steps": [{"index": 0, "action": "go", "args": ["a", "b"]}], "cost": 1, "prefix": []}
STEP = {"index": 0, "action": "go", "args": ["a", "b"]}
EXPL = {"plan_id": "r-1", "step": STEP, "changes": [], "sentence": "Before I go: ...", "strategy": "oeg",
        "minimal": True}


def test_every_step_is_shown_in_words_with_its_pddl_kept_for_the_detail_line() -> None:
    d = DisplayState()
    worded = {**PLAN, "steps": [{**STEP, "text": "go from a to b"}, {"index": 1, "action": "pick-up", "args": ["k1"]}]}
    event = d.ingest("/plan", worded)[0]
    assert [s["text"] for s in event["steps"]] == ["go from a to b", "pick up k1", "report that I am done"]
    assert [(s["action"], s["args"]) for s in d.snapshot()["steps"]] == [("go", ["a", "b"]), ("pick-up", ["k1"]),
                                                                         (None, [])]


def test_a_running_step_is_held_until_its_explanation_is_shown() -> None:
    d = DisplayState()
    d.ingest("/plan", PLAN)
    assert d.ingest("/plan_step", {"plan_id": "r-1", "step": STEP, "status": "EXECUTING", "explained": True}) == []
    assert d.ingest("/plan_step", {"plan_id": "r-1", "step": STEP, "status": "SUCCEEDED"}) == []
    events = d.ingest("/explanation", EXPL)
    assert [(e["type"], e.get("status")) for e in events] == [("explanation", None), ("step", "EXECUTING"),
                                                              ("step", "SUCCEEDED")]
    assert d.status[0] == "SUCCEEDED"


def test_a_held_step_is_shown_anyway_after_the_bounded_wait() -> None:
    now = [0.0]
    d = DisplayState(clock=lambda: now[0], hold_s=5.0)
    d.ingest("/plan", PLAN)
    d.ingest("/plan_step", {"plan_id": "r-1", "step": STEP, "status": "EXECUTING", "explained": True})
    assert d.release() == []
    now[0] = 6.0
    assert [e["status"] for e in d.release()] == ["EXECUTING"]


def test_answers_are_shown_apart_and_the_history_stays_bounded() -> None:
    d = DisplayState()
    d.ingest("/plan", PLAN)
    answer = {**EXPL, "kind": "answer", "answer": "expected"}
    del answer["minimal"]
    assert d.ingest("/explanation", answer)[0]["type"] == "answer"
    assert ("r-1", 0) not in d.explained
    for _ in range(HISTORY + 50):
        d.ingest("/human/feedback", {"kind": "verdict", "plan_id": "r-1", "step": STEP, "explicable": True})
    assert len(d.snapshot()["history"]) == HISTORY


def test_a_why_not_menu_goes_to_the_pages_and_not_to_the_history_but_its_answer_does() -> None:
    d = DisplayState()
    d.ingest("/plan", PLAN)
    base = {k: v for k, v in EXPL.items() if k != "minimal"}
    foil = {"action": "go", "args": ["b", "a"]}
    menu = {**base, "kind": "answer", "answer": "options", "question": "why_not", "changes": [],
            "result": {"kind": "why_not", "step": 0, "options": [foil]}}
    (ev,) = d.ingest("/explanation", menu)
    assert (ev["type"], ev["question"], ev["options"]) == ("answer", "why_not", [foil])
    assert d.snapshot()["history"] == []
    verdict = {**base, "kind": "answer", "answer": "costlier", "question": "why_not", "changes": []}
    (ev,) = d.ingest("/explanation", verdict)
    assert ev["question"] == "why_not" and "options" not in ev
    assert [h["answer"] for h in d.snapshot()["history"]] == ["costlier"]
