"""Shared helpers of the ROS tests (no tests here): a tiny scenario, a recorder node, isolated domains."""

from __future__ import annotations

import itertools
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from conftest import reference_backend

from oeg_ros.core.model import Model, State
from oeg_ros.core.oracle import PlanResult, Status
from oeg_ros.protocol import messages

# A rover that must calibrate before imaging and send from its base. The
# human believes neither: calibrating (step 0) and driving back (step 3)
# both surprise, so OEG explains twice, before steps 0 and 3.
TINY_ROBOT = """
(define (domain tinyrover)
  (:requirements :strips :typing)
  (:types rover waypoint camera)
  (:predicates (at ?r - rover ?w - waypoint) (link ?x - waypoint ?y - waypoint)
               (calibrated ?c - camera) (on_board ?c - camera ?r - rover)
               (have_image ?r - rover ?w - waypoint) (communicated ?w - waypoint) (base ?w - waypoint))
  (:action move :parameters (?r - rover ?x - waypoint ?y - waypoint)
    :precondition (and (at ?r ?x) (link ?x ?y))
    :effect (and (not (at ?r ?x)) (at ?r ?y)))
  (:action calibrate :parameters (?r - rover ?c - camera ?w - waypoint)
    :precondition (and (on_board ?c ?r) (at ?r ?w))
    :effect (calibrated ?c))
  (:action take_image :parameters (?r - rover ?c - camera ?w - waypoint)
    :precondition (and (at ?r ?w) (on_board ?c ?r) (calibrated ?c))
    :effect (and (have_image ?r ?w) (not (calibrated ?c))))
  (:action communicate :parameters (?r - rover ?w - waypoint ?b - waypoint)
    :precondition (and (have_image ?r ?w) (at ?r ?b) (base ?b))
    :effect (communicated ?w)))
"""
TINY_HUMAN = (
    TINY_ROBOT.replace("(on_board ?c ?r) (calibrated ?c))", "(on_board ?c ?r))")
    .replace("(at ?r ?b) (base ?b))", "(at ?r ?b))")
)
TINY_PROBLEM = """
(define (problem tiny1) (:domain tinyrover)
  (:objects rover0 - rover w0 w1 - waypoint cam0 - camera)
  (:init (at rover0 w0) (link w0 w1) (link w1 w0) (on_board cam0 rover0) (base w0))
  (:goal (communicated w1)))
"""
assert "(on_board ?c ?r) (calibrated ?c)" not in TINY_HUMAN and "(base ?b))" not in TINY_HUMAN


def write_tiny(dir_: Path) -> dict[str, str]:
    """Write the tiny scenario; return node parameters naming its files."""
    files = {"robot_domain": TINY_ROBOT, "human_domain": TINY_HUMAN, "robot_problem": TINY_PROBLEM}
    out = {}
    for key, text in files.items():
        path = dir_ / f"tiny_{key}.pddl"
        path.write_text(text)
        out[key] = str(path)
    return out


# -- a planner for unit tests: uniform-cost search, no subprocess ------------------------


# The suite's reference planner (uniform-cost search, tiny models only).
ucs_backend = reference_backend


def timeout_backend(model: Model, state: State, timeout: float = 0.0) -> PlanResult:
    return PlanResult(Status.TIMEOUT, message="planner timed out (simulated)")


# -- ROS isolation -----------------------------------------------------------------------

_ids = itertools.count()


def domain_id() -> int:
    """Return a ROS_DOMAIN_ID for one test: differs per test and (likely) per concurrent test process.

    OEG_TEST_DOMAIN_BASE and OEG_TEST_DOMAIN_SPAN give concurrent suites on one
    machine disjoint ranges (default 1..100).
    """
    base = int(os.environ.get("OEG_TEST_DOMAIN_BASE", "1"))
    span = int(os.environ.get("OEG_TEST_DOMAIN_SPAN", "100"))
    return base + (os.getpid() * 7 + next(_ids) * 13) % span


def ros_env(log_dir: Path, domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOG_DIR=str(log_dir),
               PYTHONUNBUFFERED="1")
    env.pop("ROS_STATIC_PEERS", None)
    return env


class Recorder:
    """A node on its own context that records every oeg_ros message in arrival order."""

    def __init__(self, domain: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from std_msgs.msg import String

        from oeg_ros.ros.common import QOS

        self.String = String
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = Node("recorder", context=self.ctx)
        self.events: list[tuple[str, dict[str, Any]]] = []
        self.invalid: list[tuple[str, str]] = []
        self.diag: dict[str, dict[str, str]] = {}
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._pubs: dict[str, Any] = {}
        self.sent_ns: list[int] = []  # per event: its source timestamp (0 if unknown)
        # /explanation first: when both are ready it is taken before /plan_step.
        for topic in sorted(messages.TOPICS, key=lambda t: t != "/explanation"):
            self.node.create_subscription(String, topic, self._recorder(topic), QOS[topic])
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)

    def _recorder(self, topic: str) -> Callable[[Any], None]:
        schema = messages.TOPICS[topic]

        def record(msg: Any, info: Any) -> None:  # two parameters: rclpy passes the MessageInfo too
            try:
                self.events.append((topic, messages.decode(schema, msg.data)))
            except messages.MessageError as err:
                self.invalid.append((topic, str(err)))
                return
            # When it was published (the publisher's clock, this machine's): a
            # loaded machine may hand over messages of two topics out of order.
            self.sent_ns.append(int(info.get("source_timestamp", 0)) if isinstance(info, dict) else 0)

        return record

    def _on_diag(self, msg: Any) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            values.update(_level=str(st.level[0] if isinstance(st.level, bytes) else st.level), _message=st.message)
            self.diag[st.name.removeprefix("oeg_ros: ")] = values

    def publisher(self, topic: str) -> Any:
        """Return a raw String publisher on an oeg_ros topic, with that topic's QoS."""
        from oeg_ros.ros.common import QOS

        if topic not in self._pubs:
            self._pubs[topic] = self.node.create_publisher(self.String, topic, QOS[topic])
        return self._pubs[topic]

    def publish(self, topic: str, text: str) -> None:
        """Publish raw text on an oeg_ros topic (for injecting bad messages)."""
        self.publisher(topic).publish(self.String(data=text))

    def spin_until(self, cond: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin until ``cond()`` holds; fail with the recent traffic after ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}; last events:\n"
                                     + self.dump(15))
            self.executor.spin_once(timeout_sec=0.1)

    def of(self, topic: str, **match: Any) -> list[dict[str, Any]]:
        return [p for t, p in self.events if t == topic and all(p.get(k) == v for k, v in match.items())]

    def summaries(self) -> list[dict[str, Any]]:
        return self.of("/human/feedback", kind="summary")

    def dump(self, last: int = 40) -> str:
        return "\n".join(f"{t} {json.dumps(p)[:300]}" for t, p in self.events[-last:])

    def order_problems(self) -> list[str]:
        """Return every explanation not published before its step was EXECUTING (should be none).

        Judged by the publishers' source timestamps where the middleware gives
        them: reception order across two topics is not publication order.
        """
        sent = dict[tuple[str, int], int]()
        for (topic, p), ns in zip(self.events, self.sent_ns):
            if topic == "/explanation" and not messages.is_event(p):
                sent.setdefault((p["plan_id"], p["step"]["index"]), ns)
        problems = []
        for i, ((topic, p), ns) in enumerate(zip(self.events, self.sent_ns)):
            if topic == "/plan_step" and p["status"] == "EXECUTING" and p.get("explained"):
                key = (p["plan_id"], p["step"]["index"])
                received_before = any(t == "/explanation" and not messages.is_event(q)
                                      and (q["plan_id"], q["step"]["index"]) == key for t, q in self.events[:i])
                published_before = key in sent and 0 < sent[key] <= ns
                if not (received_before or published_before):
                    problems.append(f"step {key[1]} of {key[0]} ran before its explanation")
        return problems

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()
