"""In-process tier: plansys2_bridge in one executor with a recorder that plays PlanSys2's executor by hand."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_ros_processes import TINY_PLAN
from test_ros_support import Recorder, domain_id, ucs_backend, write_tiny

from oeg_ros.core.oracle import Oracle
from oeg_ros.protocol.plansys2 import Item, Status

pytestmark = pytest.mark.ros
WAIT_S = 120.0
STEPS = [line for line in TINY_PLAN.splitlines() if line]


@pytest.fixture(autouse=True)
def _ros_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("ROS_STATIC_PEERS", raising=False)


class Plansys2Hand:
    """PlanSys2's two topics, published by hand from the recorder's node."""

    def __init__(self, rec: Recorder) -> None:
        from oeg_ros.ros.plansys2 import (
            ACTION_EXECUTION_INFO,
            ACTION_EXECUTION_INFO_QOS,
            EXECUTING_PLAN,
            EXECUTING_PLAN_QOS,
            EXECUTION_TRACE,
            EXECUTION_TRACE_QOS,
            msg_types,
            trace_type,
        )

        self.Plan, self.PlanItem, self.Info = msg_types()
        self.Event = trace_type()
        self.rec = rec
        self.plan_pub = rec.node.create_publisher(self.Plan, EXECUTING_PLAN, EXECUTING_PLAN_QOS)
        self.info_pub = rec.node.create_publisher(self.Info, ACTION_EXECUTION_INFO, ACTION_EXECUTION_INFO_QOS)
        self.trace_pub = rec.node.create_publisher(self.Event, EXECUTION_TRACE, EXECUTION_TRACE_QOS)
        self.seq = 0

    def trace(self, kind: int, index: int | None = None, detail: str = "", shift: float = 0.0) -> None:
        self.seq += 1
        action = "" if index is None else Item(float(index), STEPS[index], 1.0).full_name
        self.trace_pub.publish(self.Event(type=kind, sequence=self.seq, stamp=self.rec.node.get_clock().now().to_msg(),
                                          action=action, detail=detail, shift=shift))

    def plan(self, actions: list[str]) -> None:
        self.plan_pub.publish(self.Plan(items=[self.PlanItem(time=float(i), action=a, duration=1.0)
                                               for i, a in enumerate(actions)]))

    def info(self, index: int, status: int, actions: list[str] = STEPS) -> None:
        action = actions[index]
        name, *args = action.strip("()").split()
        self.info_pub.publish(self.Info(status=status, action_full_name=Item(float(index), action, 1.0).full_name,
                                        action=name, arguments=args))


@pytest.fixture
def bridge(tmp_path: Path) -> Iterator[tuple[Recorder, Plansys2Hand]]:
    from rclpy.parameter import Parameter

    from oeg_ros.ros.plansys2_bridge import Plansys2Bridge

    rec = Recorder(domain_id())
    files = write_tiny(tmp_path)
    params = [Parameter(k, value=v) for k, v in files.items()] + [Parameter("warm_up", value=False)]
    node = Plansys2Bridge(Oracle(ucs_backend), context=rec.ctx, parameter_overrides=params)
    rec.executor.add_node(node)
    hand = Plansys2Hand(rec)
    rec.spin_until(lambda: hand.plan_pub.get_subscription_count() >= 1
                   and hand.info_pub.get_subscription_count() >= 1, WAIT_S, "the bridge to subscribe")
    try:
        yield rec, hand
    finally:
        node.close()
        node.destroy_node()
        rec.close()


def diag(rec: Recorder) -> dict[str, str]:
    return rec.diag.get("plansys2_bridge", {})


def test_bridge_explains_as_plansys2_goes_and_flags_what_came_too_late(bridge: Any) -> None:
    rec, hand = bridge
    hand.plan(STEPS)
    # e_0 goes out at once; nothing else is due before step 0 starts.
    rec.spin_until(lambda: len(rec.of("/explainer/status")) == 1, WAIT_S, "step 0 dealt with")
    assert [e["step"]["index"] for e in rec.of("/explanation")] == [0]
    assert "late" not in rec.of("/explanation")[0]
    # PlanSys2 reports step 3 running before steps 1 and 2 are (it reports once a second; order is not promised).
    hand.info(0, Status.SUCCEEDED)
    rec.spin_until(lambda: len(rec.of("/explainer/status")) == 2, WAIT_S, "step 1 dealt with")
    hand.info(3, Status.EXECUTING)
    hand.info(1, Status.SUCCEEDED)
    hand.info(2, Status.SUCCEEDED)
    rec.spin_until(lambda: len(rec.of("/explainer/status")) == 5, WAIT_S, "steps up to the end dealt with")
    said = rec.of("/explanation")
    assert [(e["step"]["index"], e.get("late", False)) for e in said] == [(0, False), (3, True)]
    assert [s["index"] for s in rec.of("/explainer/status")] == [0, 1, 2, 3, 4]
    assert rec.of("/explainer/status")[3]["late"] is True
    rec.spin_until(lambda: diag(rec).get("late") == "1" and diag(rec).get("explanations") == "2", WAIT_S,
                   "the late count on /diagnostics")
    assert diag(rec)["plan_optimal"] == "true" and diag(rec)["cost_gap"] == "0"
    hand.info(3, Status.SUCCEEDED)
    hand.info(4, Status.SUCCEEDED)
    rec.spin_until(lambda: len(rec.of("/explainer/status")) == 6, WAIT_S, "the end dealt with")
    assert rec.of("/explainer/status")[-1]["index"] == 5


def test_bad_plansys2_messages_are_counted_and_the_bridge_keeps_serving(bridge: Any) -> None:
    rec, hand = bridge
    hand.plan(["move rover0 w0 w1"])  # not an action
    rec.spin_until(lambda: diag(rec).get("invalid") == "1", WAIT_S, "the bad plan counted")
    hand.plan(["(fly rover0 w0 w1)"])  # an action the robot model does not have
    rec.spin_until(lambda: diag(rec).get("_level") == "2", WAIT_S, "the unknown action reported as ERROR")
    assert rec.of("/explanation") == []
    hand.info(0, 9, ["(fly rover0 w0 w1)"])  # no such status
    rec.spin_until(lambda: diag(rec).get("invalid") == "2", WAIT_S, "the bad status counted")
    hand.plan(STEPS)
    rec.spin_until(lambda: bool(rec.of("/explanation")), WAIT_S, "the next good plan explained")
    assert rec.of("/explanation")[0]["plan_id"] == "plansys2-2"  # the unparsable plan was never adopted


def events(rec: Recorder) -> list[dict[str, Any]]:
    return [e for e in rec.of("/explanation") if e.get("kind") == "event"]


def test_bridge_tells_a_failure_once_from_the_trace_and_the_replan_that_follows(bridge: Any) -> None:
    from oeg_ros.protocol.events import EventType

    rec, hand = bridge
    rec.spin_until(lambda: hand.trace_pub.get_subscription_count() >= 1, WAIT_S, "the bridge to follow the trace")
    hand.plan(STEPS)
    hand.trace(EventType.PLAN_START, detail="each action as soon as it can")
    hand.info(0, Status.SUCCEEDED)
    hand.info(1, Status.SUCCEEDED)
    # action_execution_info says FAILED before the trace says why: one event, with the trace's reason.
    hand.info(2, Status.FAILED)
    hand.trace(EventType.FAILURE, 2, "(calibrated cam0)")
    hand.trace(EventType.PLAN_END, detail="failed")
    rec.spin_until(lambda: len(events(rec)) == 1, WAIT_S, "the failure told")
    (failure,) = events(rec)
    assert failure["event"] == "failure" and failure["step"]["index"] == 2 and failure["sequence"] == 2
    assert failure["sentence"] == "I could not take image with rover0 and cam0 at w1: cam0 is not calibrated."
    hand.trace(EventType.PLAN_START, detail="each action as soon as it can")
    hand.plan(STEPS[2:])
    rec.spin_until(lambda: len(events(rec)) == 2, WAIT_S, "the replan told")
    replan = events(rec)[1]
    assert replan["event"] == "replan" and replan["plan_id"] == "plansys2-2"
    assert replan.get("sequence") in (None, 4)  # PLAN_START's, if it came before the plan (two topics, no order)
    assert replan["sentence"].startswith("I have a new plan because I could not take image with rover0 and cam0 at w1")
    quiet_until = time.monotonic() + 3.0  # the report's trace_wait_s passes: still nothing more
    rec.spin_until(lambda: time.monotonic() > quiet_until, WAIT_S, "a quiet while")
    assert len(events(rec)) == 2
    rec.spin_until(lambda: diag(rec).get("events") == "2", WAIT_S, "the events counted")


def test_bridge_without_a_trace_tells_the_failure_action_execution_info_reports(bridge: Any) -> None:
    rec, hand = bridge
    hand.plan(STEPS)
    hand.info(0, Status.FAILED)
    rec.spin_until(lambda: len(events(rec)) == 1, WAIT_S, "the failure told")
    assert events(rec)[0]["sentence"].startswith("I could not calibrate")
    assert "sequence" not in events(rec)[0]


def test_a_bridge_started_again_mid_plan_does_not_tell_the_trace_s_history_again(bridge: Any,
                                                                                 tmp_path: Path) -> None:
    from rclpy.parameter import Parameter

    from oeg_ros.protocol.events import EventType
    from oeg_ros.ros.plansys2_bridge import Plansys2Bridge

    rec, hand = bridge
    rec.spin_until(lambda: hand.trace_pub.get_subscription_count() >= 1, WAIT_S, "the bridge to follow the trace")
    hand.plan(STEPS)
    hand.trace(EventType.PLAN_START)
    hand.info(0, Status.SUCCEEDED)
    hand.trace(EventType.FAILURE, 1, "(calibrated cam0)")
    rec.spin_until(lambda: len(events(rec)) == 1, WAIT_S, "the failure told")
    # A second bridge joins mid-plan (as one started again would): the trace's history reaches it.
    params = [Parameter(k, value=v) for k, v in write_tiny(tmp_path).items()] + [Parameter("warm_up", value=False)]
    again = Plansys2Bridge(Oracle(ucs_backend), context=rec.ctx, parameter_overrides=params)
    rec.executor.add_node(again)
    try:
        # (the FAILURE may also be known from the first bridge's latched /explanation, whichever comes first)
        rec.spin_until(lambda: again.trace.before_start >= 1, WAIT_S, "the history delivered to the new bridge")
        quiet_until = time.monotonic() + 1.0
        rec.spin_until(lambda: time.monotonic() > quiet_until, WAIT_S, "a quiet while")
        assert len(events(rec)) == 1
        # What happens after it started, it tells (and so does the first bridge, still up).
        hand.trace(EventType.SHIFT, detail="late", shift=2.0)
        hand.trace(EventType.SHIFT, detail="later", shift=3.0)
        rec.spin_until(lambda: len(events(rec)) == 5, WAIT_S, "two shifts told by each bridge")
        assert [e["event"] for e in events(rec)[1:]] == ["shift"] * 4
    finally:
        again.close()
        again.destroy_node()
