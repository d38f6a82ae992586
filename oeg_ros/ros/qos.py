"""The QoS of every topic an oeg_ros node writes or reads: one table, which the nodes and the docs use.

Each :class:`TopicQos` is a plain frozen value; :func:`profile` builds the
rclpy ``QoSProfile`` from it (rclpy is imported there, not at import time,
so ``oeg demo`` and the docs test can read the table without ROS).
``test/test_params.py`` checks docs/ros.md's topic table against
:data:`TOPIC_QOS`. A new topic is one line in the table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile

# PlanSys2's topic names (its ExecutorNode, jazzy-devel): relative, as PlanSys2 publishes them.
EXECUTING_PLAN = "executing_plan"
ACTION_EXECUTION_INFO = "action_execution_info"
EXECUTION_TRACE = "executor/execution_trace"  # plansys2_msgs/ExecutionEvent, newer than jazzy-devel


@dataclass(frozen=True)
class TopicQos:
    """How one topic is written (and read, when a reader keeps more than the writer).

    ``keep_all``: every sample is kept until each reader took it, so a slow
    reader slows the writer instead of losing samples (``depth`` then only
    sizes the first allocation). ``latched``: transient local, a late joiner
    gets the last ``depth`` samples. ``read_depth``: what a reader keeps, when
    it must see a whole burst of a latched topic (0: as the writer).
    """

    topic: str
    depth: int
    keep_all: bool = False
    latched: bool = False
    read_depth: int = 0
    reliable: bool = True

    def describe(self) -> str:
        """The QoS as the docs' topic table writes it, e.g. ``reliable, transient_local, keep last 1``."""
        parts = ["reliable" if self.reliable else "best_effort",
                 "transient_local" if self.latched else "volatile",
                 "keep all" if self.keep_all else f"keep last {self.depth}"]
        text = ", ".join(parts)
        return f"{text} (readers keep last {self.read_depth})" if self.read_depth else text


# Late joiners (and a restarted explainer) must see the current plan and the
# explanations given so far: both are latched. Step and status traffic is
# reliable but volatile: it is only meaningful to whoever is there. It keeps
# every sample until each reader took it (KEEP_ALL): with 0 s steps the executor
# outpaces a loaded mock human, and a KEEP_LAST queue then dropped the oldest
# steps unseen (found by `oeg soak`). Readers of /plan keep a burst (the writer
# still latches only its last plan), so every plan message of a burst is seen
# and counted. PlanSys2's topics are as its ExecutorNode offers them:
# ``rclcpp::QoS(100).transient_local()``, depth 100, and for the execution
# trace ``rclcpp::QoS(1000).transient_local()`` (a late subscriber gets the
# last 1000 events).
TOPIC_QOS: dict[str, TopicQos] = {q.topic: q for q in (
    TopicQos("/plan", depth=1, latched=True, read_depth=32),
    TopicQos("/plan_step", depth=100, keep_all=True),
    TopicQos("/explanation", depth=1000, latched=True),
    TopicQos("/explainer/status", depth=100, keep_all=True),
    TopicQos("/human/feedback", depth=100, keep_all=True),
    TopicQos("/human_model/update", depth=1000, latched=True),
    TopicQos("/human/question", depth=100, keep_all=True),
    # rclpy's default depth for every node's publisher; the recorder keeps more.
    TopicQos("/diagnostics", depth=10, read_depth=100),
    TopicQos(EXECUTING_PLAN, depth=100, latched=True),
    TopicQos(ACTION_EXECUTION_INFO, depth=100),
    TopicQos(EXECUTION_TRACE, depth=1000, latched=True),
)}


def profile(topic: str, read: bool = False) -> QoSProfile:
    """Return the rclpy profile a writer (or, with ``read``, a reader) of ``topic`` uses."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    q = TOPIC_QOS[topic]
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if q.keep_all else HistoryPolicy.KEEP_LAST,
        depth=q.read_depth if read and q.read_depth else q.depth,
        reliability=ReliabilityPolicy.RELIABLE if q.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if q.latched else DurabilityPolicy.VOLATILE,
    )
