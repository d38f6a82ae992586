"""Where the robot waited: the executor's step clock, the event logs and the timeline picture (no ROS)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from oeg_ros.protocol.timing import EventLog, StepClock, read_events
from oeg_ros.tools.timeline import breakdown, draw, rows


def mission(waits: list[float], duration: float = 1.0, start: float = 100.0) -> list[dict[str, Any]]:
    """Return an executor's events: plan at ``start``, then step k waits ``waits[k]`` s and runs ``duration``."""
    events: list[dict[str, Any]] = [{"node": "executor", "event": "plan", "plan_id": "r-1", "t": start}]
    t = start + 0.5
    for k, wait in enumerate(waits):
        for kind, dt in (("announced", 0.0), ("cleared", wait), ("started", 0.0), ("finished", duration)):
            t += dt
            events.append({"node": "executor", "event": kind, "plan_id": "r-1", "index": k, "t": t})
    return events


def test_figures_are_the_first_clearance_the_sum_of_waits_and_the_whole_run() -> None:
    timing = StepClock.from_events(mission([2.0, 0.0, 3.0])).figures()
    assert timing.first_clearance_s == pytest.approx(2.5)  # published, 0.5 s to announce, 2 s of waiting
    assert timing.waited_s == pytest.approx(5.0) and timing.longest_wait_s == pytest.approx(3.0)
    assert timing.run_s == pytest.approx(0.5 + 5.0 + 3 * 1.0)
    assert timing.line() == "timing: first_clearance_s=2.50 waited_s=5.00 run_s=8.50"


def test_a_re_announced_step_waits_from_its_first_announcement() -> None:
    clock = StepClock()
    clock.event("plan", "r-1", None, 0.0)
    for t in (1.0, 2.0, 3.0):  # PENDING three times (attempts 0, 1, 2)
        clock.event("announced", "r-1", 0, t)
    clock.event("started", "r-1", 0, 4.0)
    assert clock.figures().waited_s == pytest.approx(3.0)


def test_a_replan_s_steps_count_and_the_run_ends_at_the_last_step() -> None:
    first = mission([1.0, 0.0])
    second = [dict(e, plan_id="r-2", t=e["t"] + 10) for e in mission([0.5])]
    timing = StepClock.from_events(first + second).figures()
    assert timing.waited_s == pytest.approx(1.5)
    assert timing.run_s == pytest.approx(second[-1]["t"] - first[0]["t"])
    assert [label for label, _ in rows(first + second)] == ["plan 1 step 0", "plan 1 step 1", "plan 2 step 0"]


def test_event_logs_of_two_nodes_read_back_in_time_order_and_a_torn_line_is_skipped(tmp_path: Path) -> None:
    a, b = EventLog(tmp_path / "a.events", "executor"), EventLog(tmp_path / "b.events", "explainer")
    a.write("plan", 3.0, plan_id="r-1")
    b.write("work", 1.0, t1=2.0, planner_calls=1)
    a.close()
    b.close()
    with (tmp_path / "b.events").open("a") as fh:
        fh.write('{"node": "explainer", "ev')  # killed mid-write
    events = read_events([tmp_path / "a.events", tmp_path / "b.events", tmp_path / "missing.events"])
    assert [(e["node"], e["event"]) for e in events] == [("explainer", "work"), ("executor", "plan")]
    EventLog(None, "off").write("plan", 0.0)  # no path: nothing happens


def test_breakdown_separates_the_work_due_before_step_0_from_later_waits() -> None:
    events = mission([2.0, 0.0, 3.0])
    events += [{"node": "explainer", "event": "work", "t": 100.6, "t1": 102.4, "planner_calls": 2},
               {"node": "explainer", "event": "cleared", "plan_id": "r-1", "index": 0, "t": 102.45},
               {"node": "explainer", "event": "work", "t": 102.5, "t1": 108.0, "planner_calls": 5}]
    assert breakdown(sorted(events, key=lambda e: e["t"])) == (
        "breakdown: explainer work before step 0's clearance 1.80 s (2 planner calls); "
        "waited after step 0 3.00 s (longest 3.00 s)")


def test_timeline_is_drawn_as_a_png(tmp_path: Path) -> None:
    events = mission([2.0, 0.0]) + [{"node": "explainer", "event": "work", "t": 100.6, "t1": 102.4,
                                     "planner_calls": 2}]
    timing = draw(tmp_path / "t.png", events, "a test")
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert timing.waited_s == pytest.approx(2.0)
