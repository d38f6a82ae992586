"""Cross-process: another node on the domain forges, repeats and floods messages; the run still ends well.

The suite's recorder node is the intruder: it publishes on the oeg_ros
topics as any node on the domain could. Each test reproduces one way a
single message, or a flood of them, used to stop a run (issue 9) against
the real console scripts, and checks that the forged traffic is counted on
/diagnostics and changes nothing the human experiences.
"""

from __future__ import annotations

import json
from typing import Any

import pytest
import test_ros_processes
from test_ros_processes import RUN_TIMEOUT_S, explained, start_all
from test_ros_support import Recorder

pytestmark = pytest.mark.ros
world = test_ros_processes.world  # the fixture: nodes, the recorder, the tiny scenario on a fresh domain
STEP = [
    {"index": 0, "action": "calibrate", "args": ["rover0", "cam0", "w0"]},
    {"index": 1, "action": "move", "args": ["rover0", "w0", "w1"]},
    {"index": 2, "action": "take_image", "args": ["rover0", "cam0", "w1"]},
    {"index": 3, "action": "move", "args": ["rover0", "w1", "w0"]},
    {"index": 4, "action": "communicate", "args": ["rover0", "w1", "w0"]},
]
# A change the human model already has: harmless, but well-formed and in the vocabulary.
NOOP_CHANGE = {"kind": "init", "action": None, "atom": "(link w0 w1)", "change": "add"}


def wait_readers(rec: Recorder, readers: dict[str, int]) -> None:
    for topic, n in readers.items():
        pub = rec.publisher(topic)
        rec.spin_until(lambda pub=pub, n=n: pub.get_subscription_count() >= n, 60, f"{n} readers of {topic}")


def wait_counts(rec: Recorder, expected: dict[str, dict[str, int]]) -> None:
    def counted() -> bool:
        return all(int(rec.diag.get(node, {}).get(k, 0)) >= v for node, want in expected.items()
                   for k, v in want.items())

    try:
        rec.spin_until(counted, 60, f"diagnostics counters {expected}")
    except AssertionError as err:
        raise AssertionError(f"{err}\ncounters now: {rec.diag}") from None


def clean_finish(nodes: Any, rec: Recorder, plan_id: str) -> None:
    """The run ends as if nothing had been injected: both explanations, in time, no surprise, no timeout."""
    rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the summary")
    summary = rec.summaries()[-1]
    assert (summary["steps"], summary["surprises"], summary["explanations"]) == (5, 0, 2), summary
    assert [e for e in explained(rec) if e[0] == plan_id] == [(plan_id, 0), (plan_id, 3)]
    assert rec.order_problems() == []
    assert "no clearance" not in nodes.log("rover_executor")
    assert len(rec.summaries()) == 1


def test_forged_pending_ahead_and_repeated_executing_are_dropped_in_turn(world: Any) -> None:
    nodes, rec, files = world
    start_all(nodes, files, step_duration_s=0.5)
    rec.spin_until(lambda: bool(rec.of("/explainer/status", index=1)), RUN_TIMEOUT_S, "step 1 cleared")
    plan_id = rec.of("/plan")[0]["plan_id"]
    wait_readers(rec, {"/plan_step": 3})
    # A PENDING for step 4 (current plan, attempt 0, empty record) while step 1 runs: it used to
    # mark steps 0-3 cleared, so the explanation before step 3 was never given.
    rec.publish("/plan_step", json.dumps({"plan_id": plan_id, "step": STEP[4], "status": "PENDING",
                                          "attempt": 0, "record": []}))
    # Step 0 executing again (judged twice before), step 4 executing out of turn, and the end of
    # the plan before it came (a summary too early).
    rec.publish("/plan_step", json.dumps({"plan_id": plan_id, "step": STEP[0], "status": "EXECUTING"}))
    rec.publish("/plan_step", json.dumps({"plan_id": plan_id, "step": STEP[4], "status": "EXECUTING"}))
    end = {"index": 5, "action": None, "args": []}
    rec.publish("/plan_step", json.dumps({"plan_id": plan_id, "step": end, "status": "SUCCEEDED"}))
    clean_finish(nodes, rec, plan_id)
    wait_counts(rec, {"explainer": {"out_of_turn": 1}, "mock_human": {"duplicate": 1, "out_of_turn": 2}})


def test_plan_of_another_run_and_floods_of_unknown_plans_are_ignored_within_bounds(world: Any) -> None:
    nodes, rec, files = world
    start_all(nodes, files, step_duration_s=0.5)
    # Both have adopted the plan once the human judged step 0.
    rec.spin_until(lambda: bool(rec.of("/human/feedback", kind="verdict")), RUN_TIMEOUT_S, "step 0 judged")
    plan = rec.of("/plan")[0]
    plan_id = plan["plan_id"]
    wait_readers(rec, {"/plan": 3, "/plan_step": 3})
    # The current plan re-published by another run: it used to take over the explainer.
    rec.publish("/plan", json.dumps({**plan, "plan_id": "zzzzzzzz-1"}))
    # PENDINGs for 40 plans never published, with a large record each: they used to be kept for ever.
    record = [{"plan_id": f"ghost{k}", "index": 0, "changes": [NOOP_CHANGE] * 20} for k in range(40)]
    run = plan_id.rsplit("-", 1)[0]
    for k in range(40):
        rec.publish("/plan_step", json.dumps({"plan_id": f"{run}-{100 + k}", "step": STEP[0], "status": "PENDING",
                                              "attempt": 0, "record": record}))
    clean_finish(nodes, rec, plan_id)
    # Only the latest PENDING of an unknown plan is kept: 39 evicted, and the last one dropped
    # as never received when the run ends (or still parked).
    wait_counts(rec, {"explainer": {"foreign": 1, "evicted": 39}, "mock_human": {"foreign": 1}})


def test_flood_of_explanations_does_not_grow_the_executor_record(world: Any) -> None:
    nodes, rec, files = world
    start_all(nodes, files, step_duration_s=0.5)
    rec.spin_until(lambda: bool(rec.of("/explainer/status", index=0)), RUN_TIMEOUT_S, "step 0 cleared")
    plan_id = rec.of("/plan")[0]["plan_id"]
    wait_readers(rec, {"/explanation": 2, "/plan_step": 3})
    # 3000 explanations with the executor's plan_id and distinct steps: the next PENDING used to
    # exceed 256 KiB and abort the mission.
    for k in range(3000):
        rec.publish("/explanation", json.dumps({
            "plan_id": plan_id, "step": {"index": k, "action": None, "args": []}, "changes": [NOOP_CHANGE] * 20,
            "sentence": "forged", "strategy": "oeg", "minimal": True}))
    # PENDINGs whose record is 60000 empty objects (180 KB): validation used to take seconds and
    # hundreds of MB in each node.
    for _ in range(3):
        rec.publish("/plan_step", json.dumps({"plan_id": plan_id, "step": STEP[1], "status": "PENDING",
                                              "attempt": 0, "record": [{}] * 60000}))
    rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the summary")
    assert rec.summaries()[-1]["surprises"] == 0
    assert "mission aborted" not in nodes.log("rover_executor") and nodes.alive("rover_executor")
    assert "complete" in nodes.log("rover_executor")
    pending = rec.of("/plan_step", status="PENDING")
    assert max(len(json.dumps(p)) for p in pending) < 64 * 1024
    # The writer keeps the last 1000 of the flood for a slow reader, so how many of the few
    # forged for steps 0-5 arrive varies; those past the end are refused as invalid.
    wait_counts(rec, {"rover_executor": {"invalid": 900}, "explainer": {"invalid": 3},
                      "mock_human": {"invalid": 3}})


def test_human_model_update_naming_an_undeclared_predicate_is_refused_by_the_mock_human(world: Any) -> None:
    nodes, rec, files = world
    start_all(nodes, files, step_duration_s=0.3)
    rec.spin_until(lambda: bool(rec.of("/explanation")), RUN_TIMEOUT_S, "the first explanation")
    plan_id = rec.of("/plan")[0]["plan_id"]
    wait_readers(rec, {"/human_model/update": 3})
    rec.publish("/human_model/update", json.dumps({"plan_id": plan_id, "changes": [
        {"kind": "precondition", "action": "move", "atom": "(foo ?r)", "change": "add"}]}))
    clean_finish(nodes, rec, plan_id)
    wait_counts(rec, {"explainer": {"invalid": 1}, "mock_human": {"invalid": 1}})
    assert "undeclared predicate 'foo'" in nodes.log("mock_human")


def test_every_message_of_a_burst_of_plans_is_counted(world: Any) -> None:
    nodes, rec, files = world
    human = {**{k: files[k] for k in ("robot_domain", "robot_problem")}, "human_domain": files["human_domain"]}
    nodes.start("explainer", **human)
    nodes.start("mock_human", **human)
    wait_readers(rec, {"/plan": 3})  # the two nodes and the recorder itself
    # 30 plans at once whose steps are misnumbered (well-formed JSON, refused by both): a reader
    # keeping only the latest /plan used to see, and count, a few of them.
    steps = [{"index": 7, "action": "calibrate", "args": ["rover0", "cam0", "w0"]}]
    for k in range(30):
        rec.publish("/plan", json.dumps({"plan_id": f"burst-{k}", "steps": steps, "cost": 1, "prefix": []}))
    wait_counts(rec, {"explainer": {"invalid": 30}, "mock_human": {"invalid": 30}})
