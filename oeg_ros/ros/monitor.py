"""A listening node for benchmarks: counts what went over the topics, so a long run can be checked.

``oeg soak`` runs it beside the three nodes. It only subscribes; it tells,
per (plan_id, step), how often the executor announced EXECUTING, how often
the mock human gave a verdict and how often the explainer explained, and it
keeps every node's latest /diagnostics counters.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from oeg_ros.protocol import messages
from oeg_ros.ros.common import READ_QOS

Key = tuple[str, int]


class Monitor:
    """A node on its own context: counters of the traffic, filled while :meth:`spin_until` runs."""

    def __init__(self, domain: int) -> None:
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = Node("oeg_monitor", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.executing: Counter[Key] = Counter()  # every EXECUTING, the end of each plan included
        self.ends: set[Key] = set()  # the ends of plans (action null) among them
        self.verdicts: Counter[Key] = Counter()
        self.explained: Counter[Key] = Counter()
        self.plans: list[str] = []
        self.summaries: list[dict[str, Any]] = []
        self.invalid = 0
        self.last_event = time.monotonic()  # when the last oeg_ros message came
        self.diag: dict[str, dict[str, str]] = {}
        for topic in ("/plan", "/plan_step", "/explanation", "/human/feedback"):
            self.node.create_subscription(String, topic, self._on(topic), READ_QOS[topic])
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, READ_QOS["/diagnostics"])

    def _on(self, topic: str) -> Callable[[Any], None]:
        schema = messages.TOPICS[topic]

        def take(msg: Any) -> None:
            self.last_event = time.monotonic()
            try:
                p = messages.decode(schema, msg.data)
            except messages.MessageError:
                self.invalid += 1
                return
            if topic == "/plan":
                self.plans.append(p["plan_id"])
            elif topic == "/plan_step" and p["status"] == "EXECUTING":
                self.executing[(p["plan_id"], p["step"]["index"])] += 1
                if p["step"]["action"] is None:
                    self.ends.add((p["plan_id"], p["step"]["index"]))
            elif topic == "/explanation" and p.get("kind") == "event":
                pass  # what the executor did, in words: no step was explained
            elif topic == "/explanation":
                self.explained[(p["plan_id"], p["step"]["index"])] += 1
            elif p.get("kind") == "verdict":
                self.verdicts[(p["plan_id"], p["step"]["index"])] += 1
            elif p.get("kind") == "summary":
                self.summaries.append(p)

        return take

    def _on_diag(self, msg: Any) -> None:
        for st in msg.status:
            self.diag[st.name.removeprefix("oeg_ros: ")] = {kv.key: kv.value for kv in st.values}

    def subscribers(self) -> int:
        return int(self.node.count_subscribers("/plan_step"))

    def spin_until(self, done: Callable[[], bool], timeout: float, tick: Callable[[], None] | None = None) -> bool:
        """Spin until ``done()`` or ``timeout`` seconds; call ``tick()`` about once a second."""
        deadline = time.monotonic() + timeout
        next_tick = 0.0
        while not done():
            now = time.monotonic()
            if now > deadline:
                return False
            if tick is not None and now >= next_tick:
                tick()
                next_tick = now + 1.0
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()
