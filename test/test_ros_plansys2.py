"""Cross-process: the simulated PlanSys2 executor, plansys2_bridge and the mock human watching PlanSys2's topics.

PlanSys2 waits for nobody: with time to spare before the first action every
explanation comes before its step and nothing surprises; with steps that
take no time every explanation is late, and each is still delivered, flagged
and counted.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_ros_processes import RUN_TIMEOUT_S, TINY_PLAN, Nodes
from test_ros_support import Recorder, domain_id, write_tiny

pytestmark = pytest.mark.ros
# A drive to w1 and back before the tiny plan: valid, 2 steps above the optimum.
DETOUR_PLAN = "(move rover0 w0 w1)\n(move rover0 w1 w0)\n" + TINY_PLAN


class Plansys2Recorder(Recorder):
    """The recorder, also listening to PlanSys2's topics (with PlanSys2's QoS), in one ordered event list."""

    def __init__(self, domain: int) -> None:
        super().__init__(domain)
        from oeg_ros.ros.plansys2 import (
            ACTION_EXECUTION_INFO,
            ACTION_EXECUTION_INFO_QOS,
            EXECUTING_PLAN,
            EXECUTING_PLAN_QOS,
            msg_types,
        )

        Plan, _, Info = msg_types()
        self.node.create_subscription(
            Plan, EXECUTING_PLAN, lambda m: self.events.append(
                ("executing_plan", {"items": [(i.time, i.action, i.duration) for i in m.items]})),
            EXECUTING_PLAN_QOS)
        self.node.create_subscription(
            Info, ACTION_EXECUTION_INFO, lambda m: self.events.append(
                ("action_execution_info", {"name": m.action_full_name, "status": int(m.status)})),
            ACTION_EXECUTION_INFO_QOS)

    def first_start(self) -> dict[str, int]:
        """Return, per PlanSys2 action id, the position in the event list of its first report past NOT_EXECUTED."""
        out: dict[str, int] = {}
        for i, (topic, p) in enumerate(self.events):
            if topic == "action_execution_info" and p["status"] != 1 and not p["name"].startswith(":"):
                out.setdefault(p["name"], i)
        return out


@pytest.fixture
def ps2(tmp_path: Path) -> Iterator[tuple[Nodes, Plansys2Recorder, dict[str, str]]]:
    domain = domain_id()
    os.environ.setdefault("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    nodes, rec = Nodes(tmp_path, domain), Plansys2Recorder(domain)
    files = write_tiny(tmp_path)
    try:
        yield nodes, rec, files
    finally:
        nodes.stop()
        rec.close()


def run(nodes: Nodes, rec: Plansys2Recorder, files: dict[str, str], tmp: Path, plan: str, **sim: Any) -> dict[str, Any]:
    models = {k: files[k] for k in ("robot_domain", "robot_problem")}
    human = {**models, "human_domain": files["human_domain"]}
    (tmp / "robot.plan").write_text(plan)
    nodes.start("plansys2_bridge", **human)
    nodes.start("mock_human", **human, source="plansys2", explanation_wait_s=RUN_TIMEOUT_S)
    # Bridge, mock human and the recorder listen before PlanSys2 starts; it waits for nothing else.
    nodes.start("plansys2_executor_sim", **models, plan_file=str(tmp / "robot.plan"), min_subscribers=3, **sim)
    rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the mock human's summary")
    rec.spin_until(lambda: "plan_optimal" in rec.diag.get("plansys2_bridge", {}), 10.0, "the bridge's diagnostics")
    [summary] = rec.summaries()
    return summary


def explanations(rec: Recorder) -> list[dict[str, Any]]:
    return [e for e in rec.of("/explanation") if e.get("kind") != "event"]


def told(rec: Recorder) -> list[dict[str, Any]]:
    return [e for e in rec.of("/explanation") if e.get("kind") == "event"]


def test_with_time_before_each_step_every_explanation_is_on_time_and_nothing_surprises(ps2: Any,
                                                                                       tmp_path: Path) -> None:
    nodes, rec, files = ps2
    # PlanSys2 acts 1 s per step; the bridge gets the time its first scan needs before the first action.
    summary = run(nodes, rec, files, tmp_path, TINY_PLAN, step_duration_s=1.0, start_delay_s=30.0)
    assert summary["surprises"] == 0, summary
    assert summary.get("late", 0) == 0
    said = explanations(rec)
    assert [(e["plan_id"], e["step"]["index"]) for e in said] == [("plansys2-1", 0), ("plansys2-1", 3)]
    assert not any(e.get("late") for e in said)
    assert summary["explanations"] == 2 and summary["steps"] == 5
    # Each explanation was on the wire before PlanSys2 reported its action started.
    started = rec.first_start()
    position = {(p["plan_id"], p["step"]["index"]): i for i, (t, p) in enumerate(rec.events) if t == "/explanation"}
    plan = [line for line in TINY_PLAN.splitlines() if line]
    for (_, index), pos in position.items():
        assert pos < started[f"{plan[index]}:{index * 1000}"], f"e for step {index} came after its action started"
    diag = rec.diag["plansys2_bridge"]
    assert diag["late"] == "0" and diag["explanations"] == "2"
    assert diag["plan_optimal"] == "true" and diag["cost_gap"] == "0"


def test_with_steps_that_take_no_time_late_explanations_are_counted_and_none_is_lost(ps2: Any,
                                                                                     tmp_path: Path) -> None:
    nodes, rec, files = ps2
    summary = run(nodes, rec, files, tmp_path, DETOUR_PLAN, step_duration_s=0.0)
    said = explanations(rec)
    want = len(DETOUR_PLAN.splitlines()) + 1
    # The end's status may arrive after the summary on a loaded machine: wait for it (bounded).
    rec.spin_until(lambda: len(rec.of("/explainer/status", plan_id="plansys2-1")) >= want, 10.0, "every status")
    statuses = rec.of("/explainer/status", plan_id="plansys2-1")
    # The bridge dealt with every step and the end, in order, and published every explanation it gave.
    assert [s["index"] for s in statuses] == list(range(want))
    given = [s for s in statuses if s["changes"]]
    assert [(e["step"]["index"], e["changes"]) for e in said] == [(s["index"], s["changes"]) for s in given]
    assert len(said) == 2
    late = [e for e in said if e.get("late")]
    assert late, "with 0 s steps the scan cannot keep up, yet no explanation was flagged late"
    assert [s.get("late") for s in given] == [bool(e.get("late")) for e in said]
    rec.spin_until(lambda: rec.diag["plansys2_bridge"].get("late") == str(len(late)), 10.0, "the late count")
    diag = rec.diag["plansys2_bridge"]
    assert int(diag["late"]) == len(late) == summary["late"]
    assert summary["explanations"] == len(said)
    # The detour is PlanSys2's planner's waste: accepted, reported, never explained.
    assert diag["plan_optimal"] == "false" and diag["cost_gap"] == "2" and diag["plan_cost"] == "7"
    assert {e["step"]["index"] for e in said} == {2, 5}


def test_a_failed_action_and_the_new_executing_plan_are_followed_and_told(ps2: Any, tmp_path: Path) -> None:
    nodes, rec, files = ps2
    # Calibrating (step 0) waits 3 s for its requirements, which shifts the plan; the drive to w1 (step 1)
    # fails; PlanSys2's controller replans from where the rover stands. The trace says all of it.
    summary = run(nodes, rec, files, tmp_path, TINY_PLAN, step_duration_s=1.0, start_delay_s=30.0, fail_at_step=1,
                  wait_at_step=0, wait_s=3.0, fail_reason="the way to w1 is blocked")
    plans = rec.of("/plan")
    assert [p["plan_id"] for p in plans] == ["plansys2-1", "plansys2-2"]
    assert plans[1]["prefix"] == [{"action": "calibrate", "args": ["rover0", "cam0", "w0"]}]
    assert plans[1]["replaces"] == "plansys2-1"
    diag = rec.diag["plansys2_bridge"]
    assert diag["failures"] == "1" and diag["late"] == "0"
    # Calibrating was explained in the first plan and stays explained; the new plan needs only the drive back.
    said = [(e["plan_id"], e["step"]["index"]) for e in explanations(rec)]
    assert said[0] == ("plansys2-1", 0) and len(said) == 2 and said[1][0] == "plansys2-2"
    assert summary["plans"] == 2 and summary["surprises"] == 0, summary
    assert summary["explanations"] == 2  # the events told are not explanations
    rec.spin_until(lambda: len(told(rec)) >= 4, 10.0, "the events told")
    events = told(rec)
    assert [e["event"] for e in events] == ["wait", "shift", "failure", "replan"], events
    assert events[0]["step"]["index"] == 0 and "until" in events[0]["sentence"]
    assert events[1]["sentence"].startswith("The rest of my plan runs 3")
    assert events[2]["sentence"] == "I could not move rover0 from w0 to w1: the way to w1 is blocked."
    assert events[2]["step"] == {"index": 1, "action": "move", "args": ["rover0", "w0", "w1"]}
    assert events[3]["plan_id"] == "plansys2-2" and events[3]["sentence"].startswith(
        "I have a new plan because I could not move rover0 from w0 to w1")
    assert all("sequence" in e for e in events[:3])  # told from the trace, known by its sequence
    assert rec.diag["plansys2_bridge"]["events"] == "4"
