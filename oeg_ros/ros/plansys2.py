"""PlanSys2's topics as oeg_ros nodes use them: names, QoS, message types, conversions.

The names and QoS are those of PlanSys2's ExecutorNode, from the table in
:mod:`oeg_ros.ros.qos`; its execution trace (``executor/execution_trace``,
plansys2_msgs/ExecutionEvent) is newer than jazzy-devel. The types come from
plansys2_msgs: PlanSys2's own when a ROS installation has it, else the copy
that ./dev builds into .venv (interfaces/plansys2_msgs); a plansys2_msgs
without ExecutionEvent (an older PlanSys2) just has no trace.
"""

from __future__ import annotations

from typing import Any

from oeg_ros.core.errors import UsageError
from oeg_ros.protocol.events import NS, TraceEvent, trace_event
from oeg_ros.protocol.plansys2 import Item
from oeg_ros.ros.qos import ACTION_EXECUTION_INFO, EXECUTING_PLAN, EXECUTION_TRACE, profile

__all__ = ["ACTION_EXECUTION_INFO", "ACTION_EXECUTION_INFO_QOS", "EXECUTING_PLAN", "EXECUTING_PLAN_QOS",
           "EXECUTION_TRACE", "EXECUTION_TRACE_QOS", "items_of", "msg_types", "report_of"]

EXECUTING_PLAN_QOS = profile(EXECUTING_PLAN)
ACTION_EXECUTION_INFO_QOS = profile(ACTION_EXECUTION_INFO)
EXECUTION_TRACE_QOS = profile(EXECUTION_TRACE)


def msg_types() -> tuple[Any, Any, Any]:
    """Return (Plan, PlanItem, ActionExecutionInfo); UsageError saying how to get them when missing."""
    try:
        from plansys2_msgs.msg import ActionExecutionInfo, Plan, PlanItem
    except ImportError as err:
        raise UsageError(
            f"plansys2_msgs is not installed ({err}): run ./dev once (it builds interfaces/plansys2_msgs into "
            ".venv), or source a ROS workspace that has PlanSys2"
        ) from None
    return Plan, PlanItem, ActionExecutionInfo


def trace_type() -> Any | None:
    """Return plansys2_msgs/ExecutionEvent, or None when this plansys2_msgs has none (PlanSys2 before the trace)."""
    try:
        from plansys2_msgs.msg import ExecutionEvent
    except ImportError:
        return None
    return ExecutionEvent


def event_of(msg: Any) -> TraceEvent:
    """Convert a plansys2_msgs/ExecutionEvent; MessageError for a type PlanSys2 does not have."""
    return trace_event(int(msg.type), int(msg.sequence), int(msg.stamp.sec) * NS + int(msg.stamp.nanosec),
                       float(msg.plan_time), str(msg.action), float(msg.planned_time), float(msg.shift),
                       str(msg.detail))


def items_of(msg: Any) -> list[Item]:
    """Convert a plansys2_msgs/Plan."""
    return [Item(float(i.time), str(i.action), float(i.duration)) for i in msg.items]


def report_of(msg: Any) -> tuple[str, str, list[str], int, str]:
    """Convert a plansys2_msgs/ActionExecutionInfo into Follower.report()'s arguments."""
    return (str(msg.action_full_name), str(msg.action), [str(a) for a in msg.arguments], int(msg.status),
            str(msg.message_status))
