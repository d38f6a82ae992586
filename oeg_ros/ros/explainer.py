"""explainer: publish each sub-explanation on /explanation just before its step, then clear the step.

All reasoning lives in :class:`oeg_ros.protocol.session.Session`; this node
converts messages. It is anytime: the session's scan runs on the node's own
scan thread while the robot moves, one step per :meth:`Session.work` call,
and the subscription callbacks answer PENDING steps from the schedule as it
stands (under the session's lock), so no callback ever waits on a planner.
A step the scan has not decided yet is cleared by the scan thread the moment
it is. The scan has its own thread rather than a callback group because it
must progress whatever executor the node is added to (the in-process tests
spin all nodes in one single-threaded executor).
"""

from __future__ import annotations

import sys
import threading
import time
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
from oeg_ros.protocol import answers, messages
from oeg_ros.protocol.session import NODE_STRATEGIES, Clearance, Session
from oeg_ros.protocol.timing import EventLog
from oeg_ros.resources import demo_dir
from oeg_ros.ros.common import JsonNode, main_for


class Explainer(JsonNode):
    """Explain the executor's plan to the human model, step by step."""

    def __init__(self, oracle: Oracle | None = None, **kwargs: Any) -> None:
        super().__init__("explainer", **kwargs)
        self._given_oracle = oracle
        self.events: EventLog | None = None
        self._scanner: threading.Thread | None = None
        self._subscribed = False
        self._wake, self._stop = threading.Event(), threading.Event()
        self._deadline_timer: Any = None

    def configure(self) -> None:
        """Read the parameters and both models; open the topics this node publishes."""
        follow = self.param("follow_run", "", "executor run to follow (the run id of its plan_ids); empty: the "
                            "run of the first plan adopted; '*': any run, the latest plan takes over")
        timeline = self.param("timeline_file", "", "append the scan's work intervals here as JSON lines "
                              "(empty: off; `oeg demo --timeline` draws them)")
        max_wait = self.param("max_wait_s", 0.0, "longest wait of a PENDING step for its check; past it the step "
                              "is cleared with a safe explanation, not minimal (docs/deadlines.md); 0: no bound")
        if max_wait < 0:
            raise UsageError(f"max_wait_s must be >= 0, not {max_wait:g}")
        self.session = session_from_params(self, self._given_oracle, logger_of(self), follow=follow)
        self.session.max_wait_s = float(max_wait)
        self.oracle = self.session.oracle
        self.pub_explanation = self.json_publisher("/explanation")
        self.pub_status = self.json_publisher("/explainer/status")
        self.events = EventLog(timeline or None, "explainer")
        # The latest PENDING for a plan not received yet (one: the executor waits on one step at a time).
        self._parked: dict[str, Any] | None = None
        self._parked_evicted = 0
        self._reported = {"timeouts": 0, "planner_errors": 0}
        self._busy_s = 0.0
        self._failure = ""
        self._reporting = threading.RLock()  # both threads report; a failure goes out once, before its fallback

    def activate(self) -> None:
        """Start serving: subscribe (the latched plan arrives now) and start the scan thread."""
        if not self._subscribed:
            self._subscribed = True
            self.json_subscription("/plan", self._plan)
            self.json_subscription("/plan_step", self.on_step)
            self.json_subscription("/human_model/update", self._update)
            self.json_subscription("/human/question", self._question)
        if self.session.max_wait_s and self._deadline_timer is None:
            # A timer callback, not the scan thread: the scan thread may be inside a long planner call.
            self._deadline_timer = self.create_timer(min(0.1, self.session.max_wait_s / 4), self._overdue)
        if self._scanner is None or not self._scanner.is_alive():
            self._stop.clear()
            self._scanner = threading.Thread(target=self._scan_loop, name="explainer-scan", daemon=True)
            self._scanner.start()

    def deactivate(self) -> None:
        """Stop the scan thread (a planner call in flight ends with its own timeout)."""
        self._stop.set()
        self._wake.set()
        if self._scanner is not None:
            self._scanner.join(timeout=5.0)

    def close(self) -> None:
        if hasattr(self, "session"):
            self.session.stop()
        self.deactivate()
        if self.events is not None:
            self.events.close()

    def _event(self, kind: str, t: float, **fields: Any) -> None:
        if self.events is not None:
            self.events.write(kind, t, **fields)

    def on_step(self, payload: dict[str, Any]) -> None:
        if payload["status"] == "PENDING":
            self._pending(payload)
        elif payload["status"] == "EXECUTING" and payload.get("cleared") is False:
            self.session.passed(payload["plan_id"], payload["step"]["index"])  # the executor stopped waiting
            self._wake.set()

    # -- callbacks: cheap, never a planner call -------------------------------------------
    def _plan(self, payload: dict[str, Any]) -> None:
        plan_id, prefix, steps = messages.plan_from_payload(payload)
        self.get_logger().info(f"new plan {plan_id}: {len(steps)} steps after {len(prefix)} executed")
        self.session.start_plan(plan_id, prefix, steps, optimal=payload.get("optimal") is True)
        self._event("plan", time.time(), plan_id=plan_id)
        self._wake.set()
        self._publish_counts()
        parked, self._parked = self._parked, None
        if parked is not None and parked["plan_id"] == plan_id:
            self._pending(parked)
        elif parked is not None:
            self.drop("/plan_step", messages.StaleMessage(f"PENDING for plan {parked['plan_id']}, never received"))

    def _pending(self, payload: dict[str, Any]) -> None:
        s = self.session
        plan_id, index = payload["plan_id"], payload["step"]["index"]
        repeat = payload.get("attempt", 0) > 0
        if plan_id != s.plan_id and s.follows(plan_id) and not s.is_stale(plan_id):
            # Its /plan is on the way (or we were just restarted): keep the latest such PENDING only.
            if self._parked is not None and self._parked["plan_id"] != plan_id:
                self._parked_evicted += 1
                self._publish_counts()
            self._parked = payload
            return
        if repeat and (s.is_stale(plan_id) or index in s.cleared):
            return  # a re-announcement that crossed our clearance: already answered
        try:
            clearance = s.pending(plan_id, index, payload.get("record", ()))
        except messages.DuplicateMessage:
            if repeat:
                return  # cleared by the scan thread just now
            raise
        self._wake.set()  # the record may have restarted the scan
        if clearance is not None:
            self._publish(clearance)

    def _overdue(self) -> None:
        """Clear a step that waited ``max_wait_s`` with a safe explanation (cheap: no planner call)."""
        for clearance in self.session.overdue():
            self._wake.set()  # the scan restarted from the new human model
            self._publish(clearance)

    def _question(self, payload: dict[str, Any]) -> None:
        """Answer "Why?" on /explanation (kind answer): from the schedule as it stands, no planner call."""
        self.pub_explanation(answers.answer(self.session, payload["plan_id"], payload["step"]).payload())
        self.diag.count("answers")

    def _update(self, payload: dict[str, Any]) -> None:
        fresh = self.session.learn(payload["plan_id"], messages.changes_from_json(payload["changes"]))
        self.get_logger().info(f"human learned {len(fresh)} change(s) elsewhere; the rest of the plan is rescanned")
        self._wake.set()
        for clearance in self.session.ready():  # nothing left to scan: a waiting step need not wait
            self._publish(clearance)
        self._publish_counts()

    # -- the scan thread ----------------------------------------------------------------
    def _scan_loop(self) -> None:
        while not self._stop.is_set():
            self._wake.clear()
            if not self.session.has_work():
                self._wake.wait(1.0)
                continue
            self.guard("scan", self._scan_once)

    def _scan_once(self) -> None:
        stats = self.oracle.stats
        calls, t0 = stats.planner_calls, time.time()
        worked = self.session.work()
        t1 = time.time()
        calls = stats.planner_calls - calls
        if calls:
            self._busy_s += t1 - t0
            self.diag.set("last_planner_work", f"{t0:.3f}-{t1:.3f} s (epoch), {calls} planner calls: {worked.what}")
        self._event("work", t0, t1=round(t1, 4), planner_calls=calls, what=worked.what,
                          plan_id=self.session.plan_id or "")
        self._publish_counts()  # a planner failure is reported before the fallback it causes
        for clearance in worked.clearances:
            self._publish(clearance)

    # -- publishing (either thread) ------------------------------------------------------------
    def _publish(self, clearance: Clearance) -> None:
        expl = clearance.explanation
        index, plan_id = clearance.index, clearance.plan_id
        if expl is not None:
            self.pub_explanation(expl.payload())
            self.get_logger().info(f"step {index}: {expl.sentence}")
            self.diag.count("explanations")
        self.pub_status(clearance.status_payload())
        self._event("cleared", time.time(), plan_id=plan_id, index=index, explained=expl is not None,
                    changes=len(expl.changes) if expl else 0, reason=expl.reason if expl else "")
        with self._reporting:
            self._publish_counts()
            if expl is not None and expl.reason == "deadline":
                self.diag.count("deadlines")
                self.diag.count("deadline_features", len(expl.changes))
            elif expl is not None and not expl.minimal and clearance.message:
                self.get_logger().warning(f"plan {plan_id} step {index}: {clearance.message}")
                self.diag.count("fallbacks")
                self.diag.report(DiagnosticStatus.WARN, f"plan {plan_id} step {index}: {clearance.message}")

    def _publish_counts(self) -> None:
        with self._reporting:
            self._count()

    def _count(self) -> None:
        s = self.session
        for key, now in (("timeouts", s.timeouts), ("planner_errors", s.planner_errors)):
            if now > self._reported[key]:  # counted through Diagnostics, under its lock
                self.diag.count(key, now - self._reported[key])
                self._reported[key] = now
        self.diag.set_count("evicted", s.tracker.evicted + self._parked_evicted)
        self.diag.set("plan_id", s.plan_id or "")
        self.diag.set("known_changes", len(s.known))
        self.diag.set("scanned_steps", s.schedule.scanned)
        self.diag.set("planner_calls", self.oracle.stats.planner_calls)
        self.diag.set("planner_busy_s", f"{self._busy_s:.2f}")
        if s.failure and s.failure != self._failure:  # once per failure: a fallback's report follows it
            self._failure = s.failure
            self.diag.report(DiagnosticStatus.WARN, f"planner: {s.failure}")
        if s.broken:
            self.diag.report(DiagnosticStatus.ERROR, s.broken)
        self.diag.publish()


def session_from_params(
    node: JsonNode, oracle: Oracle | None, log: Callable[[str, str], None], follow: str = ""
) -> Session:
    """Declare the parameters every explainer node shares on ``node`` (models, strategy, planner, phrases).

    Return the Session they describe; plansys2_bridge builds its own with it.
    """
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
    session = Session(robot, human, oracle or api.make_oracle(planner, timeout), strategy, mode, narrator, log=log,
                      follow=follow)
    node.get_logger().info(f"strategy {strategy} ({mode}); {len(session.delta)} differences between models")
    return session


def logger_of(node: JsonNode) -> Callable[[str, str], None]:
    """Return log(level, message) for a Session: one call site per severity, as rclpy requires."""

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
