"""plansys2_bridge: the explainer for PlanSys2's executor, which waits for nobody.

It follows ``executing_plan`` and ``action_execution_info`` with PlanSys2's
own types and QoS, maps each PlanItem to a step, and publishes each e_k on
/explanation while the action before a_k runs (e_0 as soon as the plan is
known). An explanation that is ready only after its action started is
published anyway, flagged ``"late": true``, and counted on /diagnostics. After
each step it has dealt with it says so on /explainer/status (whether it
explained something, and whether that was late), so a listener can tell that
no explanation was lost. Replans (a new executing_plan) keep what the human
was told; failed actions are logged and counted.

The session is anytime: e_k needs the scan only up to step k, and between
PlanSys2's reports the worker scans ahead one step per job, so a report is
never queued behind more than one step's planner work.

Any plan valid in M^R is explained (PlanSys2's default planner is
satisficing): /diagnostics says whether it is optimal and its cost gap.

It also follows PlanSys2's execution trace (``executor/execution_trace``,
when this plansys2_msgs has it) and tells, on /explanation with ``kind:
event``, a failure and why, a replan and what it changes, a long wait and
for what, a shift and why (docs/events.md). That happens in the callbacks
and a timer, never on the worker: telling an event never waits behind a
scan, so it never delays a clearance.
Reasoning stays in :class:`oeg_ros.protocol.session.Session` and
:class:`oeg_ros.protocol.plansys2.Follower`; callbacks only convert messages.
"""

from __future__ import annotations

import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus

from oeg_ros.core.errors import PlanError, PlannerError
from oeg_ros.core.oracle import Oracle
from oeg_ros.protocol import messages
from oeg_ros.protocol.event_words import EventWords
from oeg_ros.protocol.events import Told, TraceFollower
from oeg_ros.protocol.plansys2 import Event, Follower, NewPlan, quality_of
from oeg_ros.ros import plansys2 as ps2  # PlanSys2's topic names and QoS: ps2.EXECUTING_PLAN, ...
from oeg_ros.ros.common import JsonNode, Worker, main_for
from oeg_ros.ros.explainer import logger_of, session_from_params
from oeg_ros.ros.plansys2 import event_of, items_of, msg_types, report_of, trace_type


class Plansys2Bridge(JsonNode):
    """Explain the plan PlanSys2 executes, step by step, as it goes."""

    def __init__(self, oracle: Oracle | None = None, **kwargs: Any) -> None:
        super().__init__("plansys2_bridge", **kwargs)
        self.params()  # declare all of the table's parameters for this node at once (ros2 param list)
        plan_topic, info_topic = self.param("executing_plan_topic"), self.param("action_execution_info_topic")
        self.session = session_from_params(self, oracle, logger_of(self))
        Plan, _, Info = msg_types()
        self.follower = Follower()
        self.pub_explanation = self.json_publisher("/explanation")
        self.pub_status = self.json_publisher("/explainer/status")
        self.pub_plan = self.json_publisher("/plan")
        self.worker = Worker(self, "plansys2-bridge-worker")
        self._next: dict[str, int] = {}  # plan_id -> first step not dealt with yet
        self._last_plan: str | None = None
        for key in ("late", "failures", "explanations", "events"):
            self.diag.set_count(key, 0)
        trace_topic = self.param("execution_trace_topic")
        self.trace = TraceFollower(
            EventWords(self.session.narrator), self.follower.locate, self._now(),
            wait_s=self.param("event_wait_s"), shift_s=self.param("event_shift_s"),
            trace_wait_s=self.param("event_trace_wait_s"), max_age_s=self.param("event_max_age_s"))
        # What was told (latched, while its writer is up): not told again.
        self.json_subscription("/explanation", self._heard)
        self.create_subscription(Plan, plan_topic, self.on_plan, ps2.EXECUTING_PLAN_QOS)
        self.create_subscription(Info, info_topic, self.on_info, ps2.ACTION_EXECUTION_INFO_QOS)
        Trace = trace_type()
        if Trace is None:
            self.get_logger().info("plansys2_msgs has no ExecutionEvent (PlanSys2 before its trace): "
                                   "failures are told from action_execution_info alone")
        else:
            self.create_subscription(Trace, trace_topic, self.on_trace, ps2.EXECUTION_TRACE_QOS)
        self.create_timer(0.25, self._poll_events)
        if self.param("warm_up"):
            self.worker.put("warm-up", self._warm_up)

    def close(self) -> None:
        self.session.stop()  # a scan in progress stops at its next candidate check
        self.worker.stop()

    # -- callbacks: convert and hand over -----------------------------------------------
    def on_plan(self, msg: Any) -> None:
        self.guard(ps2.EXECUTING_PLAN, self._adopt, items_of(msg))

    def _adopt(self, items: list[Any]) -> None:
        new = self.follower.plan(items)
        if new is None:
            self.get_logger().info("PlanSys2 published an empty plan: the executor stopped or found no plan")
            return
        self.worker.put(ps2.EXECUTING_PLAN, self._start, new)
        self._tell(self.trace.new_plan(new.plan_id, new.replaced_left, new.steps))

    def _now(self) -> int:
        # The node's clock, as PlanSys2 stamps its events with its own (sim time too, with use_sim_time).
        return int(self.get_clock().now().nanoseconds)

    def on_trace(self, msg: Any) -> None:
        self.guard(ps2.EXECUTION_TRACE, self._trace, msg)

    def _trace(self, msg: Any) -> None:
        self._tell(self.trace.take(event_of(msg), self._now()))

    def _heard(self, payload: dict[str, Any]) -> None:
        if messages.is_event(payload) and payload.get("source") == "plansys2":
            self.trace.learn(payload)

    def _poll_events(self) -> None:
        self._tell(self.trace.poll(self._now()))

    def _tell(self, told: list[Told]) -> None:
        for t in told:
            self.pub_explanation(t.payload())
            self.diag.count("events")
            self.get_logger().info(f"{t.event}: {t.sentence}")
        if told:
            self.diag.set_count("events_stale", self.trace.stale)
            self.diag.set_count("events_before_start", self.trace.before_start)
            self.diag.publish()

    def on_info(self, msg: Any) -> None:
        # The follower is updated here, at once: lateness is judged by what the executor has reported
        # when an explanation goes out, not by when the worker gets to the report.
        self.guard(ps2.ACTION_EXECUTION_INFO, self._report, *report_of(msg))

    def _report(self, full_name: str, action: str, args: list[str], status: int, message: str) -> None:
        for event in self.follower.report(full_name, action, args, status, message):
            if event.kind == "failed":
                step = self.follower.step(event.plan_id, event.index)
                self._tell(self.trace.report_failed(event.plan_id, event.index, step, event.message, self._now()))
            self.worker.put(ps2.ACTION_EXECUTION_INFO, self._event, event)

    # -- worker jobs ----------------------------------------------------------------------
    def _warm_up(self) -> None:
        # PlanSys2 starts acting as soon as it publishes a plan; what every scan from I asks
        # first (and loading the planner itself) is better done before that.
        s = self.session
        try:
            for model in (s.robot, s.human):
                s.oracle.h(model, model.init)
        except PlannerError as err:
            self.get_logger().warning(f"warm-up planner call failed: {err}")

    def _start(self, new: NewPlan) -> None:
        if new.plan_id != self.follower.plan_id:
            self.get_logger().info(f"plan {new.plan_id} was replaced before it could be explained; skipped")
            return
        s = self.session
        try:
            cost = sum(s.robot.action(step.action).cost for step in new.steps)
        except PlanError:
            cost = 0  # the session says why the plan does not fit M^R
        self.pub_plan(messages.plan_payload(new.plan_id, new.steps, cost, new.prefix, self._last_plan,
                                            "a new executing_plan" if self._last_plan else "",
                                            words=s.narrator.action_phrase))
        self._last_plan = new.plan_id
        self.get_logger().info(f"PlanSys2 plan {new.plan_id}: {len(new.steps)} steps after {len(new.prefix)} executed")
        s.start_plan(new.plan_id, new.prefix, new.steps)
        self._next = {new.plan_id: 0}  # only the current plan is ever delivered
        self._deliver(new.plan_id)
        self._report_quality()
        self.worker.put("scan", self._ahead, new.plan_id)

    def _ahead(self, plan_id: str) -> None:
        """Scan one more step while nothing is due (between PlanSys2's reports), so later e_k are ready sooner."""
        s = self.session
        if plan_id != s.plan_id or not s.has_work():
            return
        s.work()  # it clears only steps left waiting, and _deliver leaves none waiting
        self._deliver(plan_id)
        if s.has_work():
            self.worker.put("scan", self._ahead, plan_id)  # behind whatever PlanSys2 reported meanwhile

    def _report_quality(self) -> None:
        try:
            q = quality_of(self.session)
        except (PlannerError, PlanError) as err:
            self.diag.set("plan_optimal", "unknown")
            self.get_logger().warning(f"cannot tell whether the plan is optimal: {err}")
            return
        if q is None:
            self.diag.set("plan_optimal", "unknown")
            return
        self.diag.set("plan_optimal", str(q.optimal).lower())
        self.diag.set("plan_cost", q.cost)
        self.diag.set("cost_gap", q.gap)
        self.diag.publish()
        if not q.optimal:
            text = f"plan {self.session.plan_id} is not optimal in M^R: cost {q.cost}, optimum {q.optimal_cost}"
            self.get_logger().info(text + "; the planner's own waste is not explained")
            self.diag.report(DiagnosticStatus.WARN, text)

    def _event(self, event: Event) -> None:
        if event.kind == "failed":
            self.get_logger().warning(f"plan {event.plan_id} step {event.index} failed: {event.message}")
            self.diag.count("failures")
        elif event.kind == "cancelled":
            self.get_logger().info(f"plan {event.plan_id} step {event.index} was cancelled")
        elif event.kind in ("started", "done"):
            self._deliver(event.plan_id, event.frontier)

    def _deliver(self, plan_id: str, due: int = -1) -> None:
        """Deal with every step whose explanation is due; late ones go out flagged, none is skipped.

        ``due``: the frontier an event saw; the follower may already follow a
        next plan when the worker gets here (a plan that ends as the next one
        starts), and the end of this one must still be dealt with.
        """
        s = self.session
        if plan_id != s.plan_id or plan_id not in self._next:
            return
        upto = min(max(self.follower.frontier(plan_id), due), s.n)
        for index in range(self._next[plan_id], upto + 1):
            clearance = s.clear(plan_id, index)
            late = self.follower.started(plan_id, index)
            expl = clearance.explanation
            status = clearance.status_payload()
            if expl is not None:
                payload = expl.payload()
                if late:
                    payload["late"] = True
                    self.diag.count("late")
                    self.get_logger().warning(f"plan {plan_id} step {index} had started before its explanation")
                self.pub_explanation(payload)
                self.diag.count("explanations")
                self.get_logger().info(f"step {index}: {expl.sentence}")
                status["late"] = late
            self.pub_status(status)
            self._next[plan_id] = index + 1
        self.diag.set("plan_id", plan_id)
        self.diag.set("known_changes", len(s.known))
        self.diag.set_count("timeouts", s.timeouts)
        if s.failure:
            self.diag.report(DiagnosticStatus.WARN, f"planner: {s.failure}")
        if s.broken:
            self.diag.report(DiagnosticStatus.ERROR, s.broken)
        self.diag.publish()


def main(argv: list[str] | None = None) -> int:
    return main_for(Plansys2Bridge, "plansys2_bridge", argv)


if __name__ == "__main__":
    sys.exit(main())
