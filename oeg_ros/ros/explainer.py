"""explainer: publish each sub-explanation on /explanation just before its step, then clear the step.

All reasoning lives in :class:`oeg_ros.protocol.session.Session`; this node converts
messages and runs the session on a worker thread, so a planner call never
blocks a callback (nor, through a callback, the executor waiting on it).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus

from oeg_ros import api
from oeg_ros.core.errors import UsageError
from oeg_ros.core.explicability import MODES
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle
from oeg_ros.planners.pddl_io import PLANNERS
from oeg_ros.protocol import messages
from oeg_ros.protocol.session import NODE_STRATEGIES, Session
from oeg_ros.resources import demo_dir
from oeg_ros.ros.common import JsonNode, Worker, main_for


class Explainer(JsonNode):
    """Explain the executor's plan to the human model, step by step."""

    def __init__(self, oracle: Oracle | None = None, **kwargs: Any) -> None:
        super().__init__("explainer", **kwargs)
        self.session = session_from_params(self, oracle)
        self.pub_explanation = self.json_publisher("/explanation")
        self.pub_status = self.json_publisher("/explainer/status")
        self.worker = Worker(self, "explainer-worker")
        self._parked: dict[str, dict[str, Any]] = {}  # PENDING for a plan not received yet
        self.json_subscription("/plan", lambda p: self.worker.put("/plan", self._plan, p))
        self.json_subscription("/plan_step", self.on_step)
        self.json_subscription("/human_model/update", lambda p: self.worker.put("/human_model/update", self._update, p))

    def close(self) -> None:
        self.worker.stop()

    def on_step(self, payload: dict[str, Any]) -> None:
        if payload["status"] == "PENDING":
            self.worker.put("/plan_step", self._pending, payload)

    # -- worker jobs -----------------------------------------------------------------
    def _plan(self, payload: dict[str, Any]) -> None:
        plan_id, prefix, steps = messages.plan_from_payload(payload)
        self.get_logger().info(f"new plan {plan_id}: {len(steps)} steps after {len(prefix)} executed")
        self.session.start_plan(plan_id, prefix, steps)
        self._publish_counts()
        self._parked = {k: v for k, v in self._parked.items() if k == plan_id}
        parked = self._parked.pop(plan_id, None)
        if parked is not None:
            self._pending(parked)

    def _pending(self, payload: dict[str, Any]) -> None:
        s = self.session
        plan_id, index = payload["plan_id"], payload["step"]["index"]
        repeat = payload.get("attempt", 0) > 0
        if plan_id != s.plan_id and not s.is_stale(plan_id):
            self._parked[plan_id] = payload  # its /plan is on the way (or we were just restarted)
            return
        if repeat and (s.is_stale(plan_id) or index in s.cleared):
            return  # a re-announcement sent while we were still computing: already answered
        s.sync(plan_id, index, payload.get("record", ()))
        clearance = s.clear(plan_id, index)
        expl = clearance.explanation
        if expl is not None:
            self.pub_explanation(expl.payload())
            self.get_logger().info(f"step {index}: {expl.sentence}")
            self.diag.count("explanations")
        self.pub_status(clearance.status_payload())
        self._publish_counts()
        if expl is not None and not expl.minimal:
            self.get_logger().warning(f"plan {plan_id} step {index}: {clearance.message}")
            self.diag.count("fallbacks")
            self.diag.report(DiagnosticStatus.WARN, f"plan {plan_id} step {index}: {clearance.message}")

    def _update(self, payload: dict[str, Any]) -> None:
        fresh = self.session.learn(payload["plan_id"], messages.changes_from_json(payload["changes"]))
        self.get_logger().info(f"human learned {len(fresh)} change(s) elsewhere; remaining plan recomputed")
        self._publish_counts()

    def _publish_counts(self) -> None:
        s = self.session
        self.diag.counts["timeouts"] = s.timeouts
        self.diag.set("planner_errors", s.planner_errors)
        self.diag.set("plan_id", s.plan_id or "")
        self.diag.set("known_changes", len(s.known))
        if s.failure:
            self.diag.report(DiagnosticStatus.WARN, f"planner: {s.failure}")
        if s.broken:
            self.diag.report(DiagnosticStatus.ERROR, s.broken)
        self.diag.publish()


def session_from_params(node: JsonNode, oracle: Oracle | None) -> Session:
    """Declare the explainer's parameters on ``node`` (models, strategy, planner, phrases); return its Session."""
    d = demo_dir()
    rd = node.param("robot_domain", str(d / "demo_robot_domain.pddl"), "PDDL domain of the robot model M^R")
    rp = node.param("robot_problem", str(d / "demo_problem.pddl"), "PDDL problem of M^R")
    hd = node.param("human_domain", str(d / "demo_human_domain.pddl"), "PDDL domain of the human model M^H")
    hp = node.param("human_problem", "", "PDDL problem of M^H (empty: the robot's)")
    strategy = node.param("strategy", "oeg", f"one of {', '.join(NODE_STRATEGIES)}")
    mode = node.param("explicability", MODES[0], f"{' or '.join(MODES)} (docs/semantics.md)")
    planner = node.param("planner", PLANNERS[0], f"optimal planner: {' or '.join(PLANNERS)}")
    timeout = node.param("planner_timeout_s", 60.0, "seconds per planner call; on timeout a fallback is given")
    phrases = node.param("phrases", "auto", "YAML narration phrases; empty: generic sentences; "
                         "auto: the demo's phrases on the demo robot model, else generic")
    if mode not in MODES:
        raise UsageError(f"explicability must be one of {', '.join(MODES)}, not {mode!r}")
    if phrases == "auto":
        demos = [(d / f).resolve() for f in ("demo_robot_domain.pddl", "demo_temporal_robot_domain.pddl")]
        demo = Path(rd).resolve() in demos
        phrases = str(d / "demo_phrases.yaml") if demo and (d / "demo_phrases.yaml").is_file() else ""
    robot, human = api.load_pair(rd, rp, hd, hp or None)
    narrator = Narrator(robot, api.load_phrases(phrases or None))
    session = Session(robot, human, oracle or api.make_oracle(planner, timeout), strategy, mode, narrator,
                      log=logger_of(node))
    node.get_logger().info(f"strategy {strategy} ({mode}); {len(session.delta)} differences between models")
    return session


def logger_of(node: JsonNode) -> Callable[[str, str], None]:
    """Return log(level, message) for the Session: one call site per severity, as rclpy requires."""

    def log(level: str, msg: str) -> None:
        logger = node.get_logger()
        if level == "error":
            logger.error(msg)
        elif level == "warn":
            logger.warning(msg)
        else:
            logger.info(msg)

    return log


def main(argv: list[str] | None = None) -> int:
    return main_for(Explainer, "explainer", argv)


if __name__ == "__main__":
    sys.exit(main())
