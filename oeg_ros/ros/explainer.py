"""explainer: publish each sub-explanation on /explanation just before its step, then clear the step.

All reasoning lives in :class:`oeg_ros.protocol.session.Session`; this node
converts messages. It is anytime: the session's scan runs on the node's own
scan thread while the robot moves, one step per :meth:`Session.work` call,
and the subscription callbacks answer PENDING steps from the schedule as it
stands (under the session's lock), so no callback ever waits on a planner.
A step the scan has not decided yet is cleared by the scan thread the moment
it is. The scan has its own thread rather than a callback group because it
must progress whatever executor the node is added to (the in-process tests
spin all nodes in one single-threaded executor). A why-not question needs
planner calls, so it runs on a third thread (one question at a time, a
bounded queue): answers never hold up a clearance.

The executor's own failures and replans are told too, on /explanation with
``kind: event`` (:class:`oeg_ros.protocol.events.OegEvents`), in the
callbacks: telling them never waits for the scan, nor delays a clearance.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus

from oeg_ros import api
from oeg_ros.core.errors import UsageError
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle
from oeg_ros.protocol import answers, messages
from oeg_ros.protocol.event_words import EventWords
from oeg_ros.protocol.events import OegEvents, Told
from oeg_ros.protocol.session import Clearance, Session
from oeg_ros.protocol.timing import EventLog
from oeg_ros.ros.common import JsonNode, main_for

QUEUED_QUESTIONS = 8  # why-not questions waiting for the answer thread; more are refused (counted)


class Explainer(JsonNode):
    """Explain the executor's plan to the human model, step by step."""

    def __init__(self, oracle: Oracle | None = None, **kwargs: Any) -> None:
        super().__init__("explainer", **kwargs)
        self._given_oracle = oracle
        self.events: EventLog | None = None
        self._scanner: threading.Thread | None = None
        self._subscribed = False
        self._wake, self._stop = threading.Event(), threading.Event()
        self._asked: queue.Queue[answers.Prepared | None] = queue.Queue(maxsize=QUEUED_QUESTIONS)
        self._answerer: threading.Thread | None = None
        self._deadline_timer: Any = None

    def configure(self) -> None:
        """Read the parameters and both models; open the topics this node publishes."""
        self.params()  # declare all of the table's parameters for this node at once (ros2 param list)
        follow, timeline = self.param("follow_run"), self.param("timeline_file")
        self.question_budget = self.param("question_budget_s")
        max_wait = self.param("max_wait_s")
        if max_wait < 0:
            raise UsageError(f"max_wait_s must be >= 0, not {max_wait:g}")
        self.session = session_from_params(self, self._given_oracle, logger_of(self), follow=follow)
        self.session.max_wait_s = float(max_wait)
        self.oracle = self.session.oracle
        self.pub_explanation = self.json_publisher("/explanation")
        self.pub_status = self.json_publisher("/explainer/status")
        self.events = EventLog(timeline or None, "explainer")
        self.told_events = OegEvents(EventWords(self.session.narrator))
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
            # What was told before a restart (latched), before the latched plan: not told again.
            self.json_subscription("/explanation", self._heard)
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
        if self._answerer is None or not self._answerer.is_alive():
            self._answerer = threading.Thread(target=self._answer_loop, name="explainer-answers", daemon=True)
            self._answerer.start()

    def deactivate(self) -> None:
        """Stop the scan and answer threads (a planner call in flight ends with its own timeout)."""
        self._stop.set()
        self._wake.set()
        try:
            self._asked.put_nowait(None)
        except queue.Full:
            pass  # the thread sees the stop flag after the question it is on
        for thread in (self._scanner, self._answerer):
            if thread is not None:
                thread.join(timeout=5.0)
        self._answerer = None

    def close(self) -> None:
        if hasattr(self, "session"):
            self.session.stop()
        self.deactivate()
        if self.events is not None:
            self.events.close()

    def _event(self, kind: str, t: float, **fields: Any) -> None:
        if self.events is not None:
            self.events.write(kind, t, **fields)

    def _heard(self, payload: dict[str, Any]) -> None:
        if messages.is_event(payload):
            self.told_events.learn(payload)

    def _tell(self, told: list[Told]) -> None:
        for t in told:
            self.pub_explanation(t.payload())
            self.diag.count("events")
            self.get_logger().info(f"{t.event}: {t.sentence}")

    def on_step(self, payload: dict[str, Any]) -> None:
        if payload["status"] != "PENDING" and self.session.follows(payload["plan_id"]):
            self._tell(self.told_events.step(payload["plan_id"], payload["step"]["index"],
                                             messages.step_from_json(payload["step"]), payload["status"],
                                             payload.get("message", "")))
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
        self._tell(self.told_events.plan(plan_id, prefix, steps, payload.get("replaces")))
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
        """Answer on /explanation (kind answer); a why-not with a foil goes to the answer thread."""
        q = answers.Question.from_payload(payload)
        if not q.needs_planner:
            self.pub_explanation(answers.ask(self.session, q).payload())  # from the schedule, no planner call
            self.diag.count("answers")
            return
        prepared = answers.prepare(self.session, q, self.question_budget)  # MessageError: a bad foil or step
        try:
            self._asked.put_nowait(prepared)
        except queue.Full:
            raise messages.MessageError(f"{QUEUED_QUESTIONS} why-not questions are waiting already") from None

    def _answer_loop(self) -> None:
        while not self._stop.is_set():
            prepared = self._asked.get()
            if prepared is None:
                return
            self.guard("/human/question", self._answer, prepared)

    def _answer(self, prepared: answers.Prepared) -> None:
        answer = prepared.run()
        self.pub_explanation(answer.payload())
        self.diag.count("answers")
        if answer.about == "not_sure":
            self.diag.count("answers_not_sure")
        if answers.record(self.session, answer):  # told now: the rest of the plan is rescanned
            self._wake.set()
            for clearance in self.session.ready():
                self._publish(clearance)
        self._publish_counts()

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
    rd, rp, hd, hp = (node.param(n) for n in ("robot_domain", "robot_problem", "human_domain", "human_problem"))
    strategy, mode, phrases = node.param("strategy"), node.param("explicability"), node.param("phrases")
    planner, timeout = node.param("planner"), node.param("planner_timeout_s")
    robot, human = api.load_pair(rd, rp, hd, hp or None)
    narrator = Narrator(robot, api.phrases_for(rd, phrases))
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
