"""Recordings: MCAP files of a run that an independent reader (rosbags) decodes, and ``oeg replay``.

The file tests need no ROS graph (messages are serialized with rclpy's own
serializer); the end-to-end test records a real ``oeg demo`` run on its own
ROS_DOMAIN_ID and reads it back with rosbags, which shares no code with the
writer (mcap) nor with our reader (mcap-ros2-support).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from test_ros_support import domain_id, ros_env, write_tiny

from oeg_ros.core.errors import MessageError, UsageError
from oeg_ros.protocol import messages
from oeg_ros.recording import recording, transcript

STEP0 = {"index": 0, "action": "calibrate", "args": ["rover0", "cam0", "w0"]}
END = {"index": 1, "action": None, "args": []}


def serialized(text: str) -> bytes:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    return bytes(serialize_message(String(data=text)))


def publish_times(path: Path) -> list[int]:
    """The publish_time of each message of the JSON topics, in file order (as recording.read yields them)."""
    from mcap.reader import make_reader

    with path.open("rb") as fh:
        return [m.publish_time for _, ch, m in make_reader(fh).iter_messages(log_time_order=False)
                if ch.topic in messages.TOPICS]


def read_with_rosbags(path: Path) -> list[tuple[str, str, Any]]:
    """Return (topic, type, message) in log-time order, decoded by rosbags alone."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        return [(c.topic, c.msgtype, reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()]


def oeg_command() -> list[str]:
    oeg = Path(sys.executable).parent / "oeg"
    return [str(oeg)] if oeg.is_file() else [sys.executable, "-m", "oeg_ros"]


def test_the_diagnostics_schema_carries_every_dependency_once_in_rosbag2_layout() -> None:
    from rosbags.typesys import get_types_from_msg

    text = recording.message_definition(recording.DIAGNOSTICS)
    deps = re.findall(r"^MSG: (\S+)$", text, flags=re.M)
    assert deps == ["std_msgs/Header", "builtin_interfaces/Time", "diagnostic_msgs/DiagnosticStatus",
                    "diagnostic_msgs/KeyValue"]
    assert text.count("=" * 80 + "\nMSG: ") == len(deps)
    # The main definition parses on its own terms in an independent parser.
    main = text.split("=" * 80)[0]
    assert "diagnostic_msgs/msg/DiagnosticArray" in get_types_from_msg(main, recording.DIAGNOSTICS)
    assert recording.message_definition(recording.STRING).strip().endswith("string data")


def test_messages_sharing_one_publish_time_read_back_in_arrival_order(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    rec = recording.Recording(path)
    texts = [json.dumps({"plan_id": "r-1", "step": dict(STEP0, index=i), "status": "PENDING"}) for i in range(50)]
    for text in texts:
        rec.add("/plan_step", serialized(text), publish_time_ns=1)  # all claim the same publish time
    rec.close()
    rec.close()  # closing twice is harmless (the node closes on shutdown and on the summary)
    got = read_with_rosbags(path)
    assert [(t, ty) for t, ty, _ in got] == [("/plan_step", recording.STRING)] * 50
    assert [m.data for _, _, m in got] == texts
    assert [e.payload for e in recording.read(path)] == [json.loads(t) for t in texts]


def test_a_bad_recording_is_an_error_naming_the_file_and_the_message(tmp_path: Path) -> None:
    with pytest.raises(UsageError, match="not found"):
        list(recording.read(tmp_path / "none.mcap"))
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all" * 10)
    with pytest.raises(UsageError, match="junk.mcap is not a readable MCAP recording: no whole chunk"):
        list(recording.read(junk))
    with pytest.raises(UsageError, match="does not exist"):
        recording.Recording(tmp_path / "no" / "such" / "dir.mcap")
    bad = tmp_path / "bad.mcap"
    rec = recording.Recording(bad)
    rec.add("/explanation", serialized('{"plan_id": 3}'))
    rec.close()
    with pytest.raises(MessageError, match=r"bad.mcap: message 0 on /explanation"):
        list(recording.read(bad))


def test_a_recording_cut_short_reads_back_up_to_its_last_whole_chunk(tmp_path: Path) -> None:
    path = tmp_path / "cut.mcap"
    rec = recording.Recording(path)
    texts = [json.dumps({"plan_id": "r-1", "step": dict(STEP0, index=i), "status": "PENDING",
                         "message": "x" * 900}) for i in range(300)]  # several chunks
    for text in texts:
        rec.add("/plan_step", serialized(text))
    rec.close()
    data = path.read_bytes()
    (tmp_path / "killed.mcap").write_bytes(data[: len(data) * 2 // 3])  # no summary, a chunk cut in two
    got = [e.payload for e in recording.read(tmp_path / "killed.mcap")]
    assert 0 < len(got) < len(texts)
    assert got == [json.loads(t) for t in texts[: len(got)]]


def note(plan_id: str, index: int, sentence: str, minimal: bool = True) -> dict[str, Any]:
    return {"plan_id": plan_id, "step": dict(STEP0, index=index), "changes": [], "sentence": sentence,
            "strategy": "oeg", "minimal": minimal}


def test_replay_tells_an_explanation_at_its_step_even_when_recorded_after_it() -> None:
    plan = messages.plan_payload("r-1", [messages.step_from_json(STEP0)], 1)  # type: ignore[list-item]
    events = [
        ("/plan", plan),
        ("/plan_step", {"plan_id": "r-1", "step": STEP0, "status": "PENDING"}),
        ("/plan_step", {"plan_id": "r-1", "step": STEP0, "status": "EXECUTING", "explained": True}),
        ("/explanation", note("r-1", 0, "Before I calibrate: it must.", minimal=False)),  # overtaken
        ("/human/feedback", {"kind": "verdict", "plan_id": "r-1", "step": STEP0, "explicable": True}),
        ("/plan_step", {"plan_id": "r-1", "step": STEP0, "status": "SUCCEEDED"}),
        ("/plan_step", {"plan_id": "r-1", "step": END, "status": "EXECUTING"}),
        ("/human/feedback", {"kind": "verdict", "plan_id": "r-1", "step": END, "explicable": False}),
        ("/plan_step", {"plan_id": "r-1", "step": END, "status": "SUCCEEDED"}),
        ("/human/feedback", {"kind": "summary", "plan_id": "r-1", "steps": 1, "explanations": 1, "features": 0,
                             "surprises": 1}),
    ]
    assert list(transcript.replay(events)) == [
        "plan r-1: 1 steps, cost 1",
        "  >> Before I calibrate: it must.  [fallback: not minimal]",
        transcript.step_line(0, "(calibrate rover0 cam0 w0)", True),
        transcript.step_line(1, "done", False),
        "predicted share: - (per step: none)",
        "summary: steps=1 explanations=1 features=0 surprises=1",
    ]


@pytest.mark.ros
def test_a_recorded_demo_reads_back_with_rosbags_and_replays_as_it_was_printed(tmp_path: Path) -> None:
    files = write_tiny(tmp_path)
    out = tmp_path / "run.mcap"
    env = ros_env(tmp_path / "ros_log", domain_id())
    cmd = [*oeg_command(), "demo", "--step-duration", "0", "--domain-id", env["ROS_DOMAIN_ID"], "--record", str(out),
           "--robot-domain", files["robot_domain"], "--robot-problem", files["robot_problem"],
           "--human-domain", files["human_domain"]]
    demo = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        stdout, stderr = demo.communicate(timeout=300)
    finally:
        if demo.poll() is None:
            os.killpg(demo.pid, signal.SIGKILL)
    assert demo.returncode == 0, stdout + stderr
    printed = stdout.splitlines()
    # The person's view: from the first plan through the summary (the demo's own lines come before and after).
    printed = printed[next(i for i, line in enumerate(printed) if line.startswith("plan ")):
                      next(i for i, line in enumerate(printed) if line.startswith("summary: ")) + 1]

    got = read_with_rosbags(out)
    types = {t: ty for t, ty, _ in got}
    assert {t: types[t] for t in messages.TOPICS if t in types} == dict.fromkeys(
        ["/plan", "/plan_step", "/explanation", "/explainer/status", "/human/feedback"], recording.STRING)
    assert types["/diagnostics"] == recording.DIAGNOSTICS
    assert {s.name for _, _, m in got if hasattr(m, "status") for s in m.status} >= {
        "oeg_ros: explainer", "oeg_ros: mock_human", "oeg_ros: rover_executor"}
    # rosbags and our reader see the same messages in the same order.
    payloads = [(t, json.loads(m.data)) for t, _, m in got if t in messages.TOPICS]
    ours = [(e.topic, e.payload) for e in recording.read(out) if e.topic in messages.TOPICS]
    assert payloads == ours

    # Order as the run had it: the plan first, each step PENDING, EXECUTING, SUCCEEDED in turn,
    # every explanation before its step runs, the summary last of all the human said.
    assert payloads[0][0] == "/plan"
    plan_id = payloads[0][1]["plan_id"]
    steps = [(p["step"]["index"], p["status"]) for t, p in payloads if t == "/plan_step" and p["status"] != "PENDING"]
    assert steps == [(i, s) for i in range(6) for s in ("EXECUTING", "SUCCEEDED")]
    # "Before its step" by the publishers' clocks (the MCAP publish_time is each message's source
    # timestamp): the recorder may take two topics' messages out of order, as the test recorder may.
    sent = publish_times(out)
    running = [sent[i] for i, (t, p) in enumerate(payloads) if t == "/plan_step" and p["status"] == "EXECUTING"]
    said = [(sent[i], p["step"]["index"]) for i, (t, p) in enumerate(payloads) if t == "/explanation"]
    assert len(said) == 2  # calibrating and driving back to the base surprise this human
    assert all(when < running[k] for when, k in said)
    feedback = [p for t, p in payloads if t == "/human/feedback"]
    assert [p["kind"] for p in feedback] == ["verdict"] * 6 + ["summary"]
    assert all(p["plan_id"] == plan_id for p in feedback)
    # The sentences recorded are the ones the demo printed, in the same order.
    assert [f"  >> {p['sentence']}" for t, p in payloads if t == "/explanation"] == [
        line for line in printed if line.startswith("  >> ")]

    replay = subprocess.run([*oeg_command(), "replay", str(out)], env=env, capture_output=True, text=True,
                            timeout=120)
    assert replay.returncode == 0, replay.stderr
    assert replay.stdout.splitlines() == printed
