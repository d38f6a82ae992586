"""rover_executor: a simulated executor that runs the robot plan step by step.

For each step it announces PENDING on /plan_step, waits until the explainer
has cleared the step on /explainer/status (so an explanation is always out
before the step runs), then EXECUTING, then SUCCEEDED or FAILED. An injected
failure leaves the world unchanged; the executor replans from the current
state and publishes the new plan under a new plan_id, with the executed
prefix so the other nodes know where the world stands.

It also measures where it stood still (:class:`~oeg_ros.protocol.timing.StepClock`):
first_clearance_s, waited_s and run_s on /diagnostics, and with
``timeline_file`` every step event as a JSON line for ``oeg demo --timeline``.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

from oeg_ros import api
from oeg_ros.core.errors import MessageError, UsageError
from oeg_ros.core.model import Step, read_plan
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle
from oeg_ros.protocol import messages
from oeg_ros.protocol.receipts import Receipts
from oeg_ros.protocol.timing import EventLog, StepClock
from oeg_ros.ros.common import JsonNode, main_for, run_mission


class RoverExecutor(JsonNode):
    """Plan (or load), publish, and simulate the robot's plan."""

    def __init__(self, oracle: Oracle | None = None, **kwargs: Any) -> None:
        super().__init__("rover_executor", **kwargs)
        self._given_oracle = oracle
        self.run_id = messages.new_run_id()
        self.clock = StepClock()
        self.events: EventLog | None = None  # the timeline file, opened in configure
        self.receipts = Receipts()  # what was explained in this run (bounded), sent with every PENDING
        self.done = threading.Event()
        self.exit_code = 0
        self._cond = threading.Condition()
        self._waiting: tuple[str, int] | None = None
        self._clearance: dict[str, Any] | None = None
        self._cleared: set[tuple[str, int]] = set()
        self._plan_id = ""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def configure(self) -> None:
        """Read the parameters, load M^R and compute (or check) the robot plan; open the topics."""
        par = self.params()
        self.step_duration = par["step_duration_s"]
        self.wait_for_explainer = par["wait_for_explainer"]
        self.clearance_timeout = par["clearance_timeout_s"]
        self.announce_period = par["announce_period_s"]
        self.fail_at_step = par["fail_at_step"]
        self.fail_every = par["fail_every"]
        self.missions = par["missions"]
        self.min_subscribers = par["min_subscribers"]
        self.discovery_timeout = par["discovery_timeout_s"]
        dom, prob = par["robot_domain"], par["robot_problem"]
        plan_file, timeline = par["plan_file"], par["timeline_file"]
        phrases = par["phrases"]
        if self.step_duration < 0 or self.clearance_timeout < 0 or self.announce_period <= 0:
            raise UsageError("step_duration_s and clearance_timeout_s must be >= 0, announce_period_s > 0")
        if self.fail_every < 0 or self.missions < 1:
            raise UsageError("fail_every must be >= 0 and missions >= 1")
        self.robot = api.load_pair(dom, prob)[0]
        self.narrator = Narrator(self.robot, api.phrases_for(dom, phrases))
        self.oracle = self._given_oracle or api.make_oracle(par["planner"], par["planner_timeout_s"])
        given = read_plan(plan_file) if plan_file else None
        self.steps, self.cost = api.robot_plan(self.oracle, self.robot, given)
        self.get_logger().info(f"robot plan: {len(self.steps)} steps, cost {self.cost}")

        self.pub_plan = self.json_publisher("/plan")
        self.pub_step = self.json_publisher("/plan_step")
        self.sub_status = self.json_subscription("/explainer/status", self.on_status)
        # What was said is recorded as soon as it is heard: an explainer that dies between
        # explaining a step and clearing it must not repeat the explanation once restarted.
        self.json_subscription("/explanation", self.on_explanation)
        self.events = EventLog(timeline or None, "executor")

    def activate(self) -> None:
        """Start the mission (on its own thread: it waits for clearances the executor delivers)."""
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._mission_guarded, name="mission", daemon=True)
            self._thread.start()

    def deactivate(self) -> None:
        """Stop the mission where it is (a later activation starts it again, under the same run)."""
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def close(self) -> None:
        self.deactivate()
        if self.events is not None:
            self.events.close()

    def _mark(self, kind: str, plan_id: str, index: int | None = None) -> None:
        """Note a step event on the clock (and in the timeline file); figures go on /diagnostics."""
        t = time.time()
        self.clock.event(kind, plan_id, index, t)
        if self.events is not None:
            self.events.write(kind, t, plan_id=plan_id, **({} if index is None else {"index": index}))
        if kind != "announced":
            for key, value in self.clock.figures().values().items():
                self.diag.set(key, value)

    # -- clearances --------------------------------------------------------------
    def on_status(self, payload: dict[str, Any]) -> None:
        key = (payload["plan_id"], payload["index"])
        with self._cond:
            if key == self._waiting and self._clearance is None:
                self._clearance = payload
                self._cleared.add(key)
                self._cond.notify_all()
                return
            seen = key in self._cleared
            current = payload["plan_id"] == self._plan_id
        if seen:
            raise messages.DuplicateMessage(f"step {key[1]} of plan {key[0]} was cleared already")
        if not current:
            raise messages.StaleMessage(f"clearance for plan {key[0]}, which is not the current plan")
        raise messages.StaleMessage(f"clearance for step {key[1]}, which is not the step waiting")

    def on_explanation(self, payload: dict[str, Any]) -> None:
        if messages.is_event(payload):
            return  # an event told: nothing was explained to run a step
        # Explanations of other runs (e.g. the latched log of an earlier executor) are not ours to record.
        if not payload["plan_id"].startswith(self.run_id + "-"):
            return
        if messages.is_answer(payload):
            # An answer runs no step, but what a why-not told the person must outlive the explainer too.
            if payload.get("told"):
                self._receipt(payload["plan_id"], payload["step"]["index"], payload["told"], answer=True)
            return
        self._receipt(payload["plan_id"], payload["step"]["index"], payload["changes"])

    def _receipt(self, plan_id: str, index: int, changes: list[dict[str, Any]], answer: bool = False) -> None:
        with self._cond:
            before = self.receipts.evicted
            try:
                (self.receipts.tell if answer else self.receipts.add)(plan_id, index, changes)
            finally:
                evicted = self.receipts.evicted - before
        if evicted:
            self.get_logger().warning(f"record of explanations full: {evicted} oldest receipt(s) dropped")
            self.diag.set_count("evicted", self.receipts.evicted)
            self.diag.publish()

    def _await_clearance(self, plan_id: str, index: int, step: Step | None) -> dict[str, Any] | None:
        """Announce the step PENDING until cleared or the timeout passes; return the clearance."""
        with self._cond:
            self._waiting, self._clearance = (plan_id, index), None
            self.receipts.reach(index)
        deadline = time.monotonic() + self.clearance_timeout
        attempt = 0
        while True:
            with self._cond:
                record = self.receipts.record()
            self._publish_step(plan_id, index, step, "PENDING", attempt=attempt, record=record)
            if not self.wait_for_explainer:
                return None
            with self._cond:
                wait = max(0.0, min(self.announce_period, deadline - time.monotonic()))
                self._cond.wait_for(lambda: self._clearance is not None or self._stop.is_set(), timeout=wait)
                got = self._clearance
                if got is not None or self._stop.is_set() or time.monotonic() >= deadline:
                    self._waiting = None
                    break
            attempt += 1
        if got is None and not self._stop.is_set():
            self.get_logger().warning(
                f"no clearance for step {index} of plan {plan_id} within {self.clearance_timeout:g} s; executing it"
            )
            self.diag.count("timeouts")
        elif got is not None:
            self._mark("cleared", plan_id, index)
            try:
                self._receipt(plan_id, index, got["changes"])
            except MessageError as err:
                self.drop("/explainer/status", err)
        return got

    # -- the mission ------------------------------------------------------------------
    def _publish_step(self, plan_id: str, index: int, step: Step | None, status: str, **extra: Any) -> None:
        if status != "PENDING" or not extra.get("attempt"):
            kind = {"PENDING": "announced", "EXECUTING": "started", "SUCCEEDED": "finished"}
            self._mark(kind.get(status, status.lower()), plan_id, index)
        payload = {"plan_id": plan_id, "step": messages.step_json(index, step), "status": status, **extra}
        self.pub_step(payload)

    def _wait_for_subscribers(self) -> None:
        """Wait until /plan_step and /plan have ``min_subscribers`` readers and the explainer's clearances
        can reach us: discovery then happens before the plan is published, not in the first clearance."""
        if self.min_subscribers <= 0:
            return
        deadline = time.monotonic() + self.discovery_timeout
        pubs = [p.publisher for p in (self.pub_step, self.pub_plan)]  # type: ignore[attr-defined]

        def count() -> int:
            return min(p.get_subscription_count() for p in pubs)

        def ready() -> bool:
            explainer = not self.wait_for_explainer or self.sub_status.get_publisher_count() > 0
            return count() >= self.min_subscribers and explainer

        while not ready() and time.monotonic() < deadline and not self._stop.wait(0.05):
            pass
        if not ready():
            self.get_logger().warning(f"only {count()} of {self.min_subscribers} subscribers on /plan_step "
                                      "and /plan (or no explainer yet); starting")

    def _mission_guarded(self) -> None:
        run_mission(self, self._mission, self._stop, self.done)

    def _mission(self) -> None:
        state = self.robot.init
        executed: list[Step] = []
        steps, cost, seq, replaces, reason = self.steps, self.cost, 1, None, ""
        failed_once, mission, done_steps = False, 1, 0
        self._wait_for_subscribers()
        while not self._stop.is_set():
            plan_id = messages.plan_id_for(self.run_id, seq)
            with self._cond:
                self._plan_id = plan_id
                self.receipts.new_plan(plan_id, len(steps))
                self.diag.set_count("evicted", self.receipts.evicted)
            self._mark("plan", plan_id)
            # Optimal: robot_plan checks a given plan optimal, and plans (and replans) with an optimal planner.
            self.pub_plan(messages.plan_payload(plan_id, steps, cost, executed, replaces, reason,
                                                words=self.narrator.action_phrase, optimal=True))
            self.get_logger().info(f"plan {plan_id}: {len(steps)} steps, cost {cost}")
            failed_at = None
            for index in range(len(steps) + 1):
                step = steps[index] if index < len(steps) else None
                got = self._await_clearance(plan_id, index, step)
                if self._stop.is_set():
                    return
                self._publish_step(plan_id, index, step, "EXECUTING",
                                   cleared=got is not None, explained=bool(got and got["changes"]),
                                   **({"changes": got["changes"]} if got and got["changes"] else {}))
                if step is not None and self._stop.wait(self.step_duration):
                    return
                every = self.fail_every > 0 and step is not None and (done_steps + 1) % self.fail_every == 0
                if step is not None and (every or (index == self.fail_at_step and not failed_once)):
                    failed_once, failed_at, done_steps = True, index, done_steps + 1
                    self._publish_step(plan_id, index, step, "FAILED", message="injected failure")
                    self.get_logger().warning(f"step {index} {step.text()} failed (injected); replanning")
                    break
                if step is not None:
                    state = self.robot.ground(step).apply(state)
                    executed.append(step)
                    done_steps += 1
                self._publish_step(plan_id, index, step, "SUCCEEDED")
            seq, replaces = seq + 1, plan_id
            if failed_at is None:
                self.get_logger().info(f"plan {plan_id} complete; {self.clock.figures().line()}")
                self.diag.publish()
                if mission >= self.missions:
                    return
                # Another mission: the world starts again from the problem's initial state.
                mission, state, executed = mission + 1, self.robot.init, []
                steps, cost, reason = self.steps, self.cost, f"mission {mission} of {self.missions}"
                continue
            steps, cost = api.robot_plan(self.oracle, self.robot.with_init(state), None)
            reason = f"step {failed_at} failed"


def main(argv: list[str] | None = None) -> int:
    return main_for(RoverExecutor, "rover_executor", argv)


if __name__ == "__main__":
    sys.exit(main())
