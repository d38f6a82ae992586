"""PlanSys2's topics as oeg_ros nodes use them: names, QoS, message types, conversions.

The QoS are those of PlanSys2's ExecutorNode (jazzy-devel): ``executing_plan``
is ``rclcpp::QoS(100).transient_local()`` (reliable, transient local, depth
100) and ``action_execution_info`` is depth 100 (reliable, volatile). Its
execution trace, ``executor/execution_trace`` (plansys2_msgs/ExecutionEvent,
newer than jazzy-devel), is ``rclcpp::QoS(1000).transient_local()``: a late
subscriber gets the last 1000 events. The types come from plansys2_msgs:
PlanSys2's own when a ROS installation has it, else the copy that ./dev
builds into .venv (interfaces/plansys2_msgs); a plansys2_msgs without
ExecutionEvent (an older PlanSys2) just has no trace.
"""

from __future__ import annotations

from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from oeg_ros.core.errors import UsageError
from oeg_ros.protocol.events import NS, TraceEvent, trace_event
from oeg_ros.protocol.plansys2 import Item

EXECUTING_PLAN = "executing_plan"
ACTION_EXECUTION_INFO = "action_execution_info"
EXECUTING_PLAN_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
ACTION_EXECUTION_INFO_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
EXECUTION_TRACE = "executor/execution_trace"  # relative, as PlanSys2's: in the executor's namespace
EXECUTION_TRACE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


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
