"""mock_human: the test stand-in for a person watching the robot.

It applies every change it hears on /explanation (and learns on
/human_model/update), judges each EXECUTING step with the core, publishes
the verdict on /human/feedback and, when the plan finishes, a summary. With
``transcript:=true`` it also prints what it experiences, for ``oeg demo``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

from oeg_ros import api
from oeg_ros.core.errors import PlannerError, UsageError
from oeg_ros.core.explicability import MODES
from oeg_ros.core.oracle import Oracle
from oeg_ros.human.observer import Observer, prediction_line, summary_line
from oeg_ros.planners.pddl_io import PLANNERS
from oeg_ros.protocol import messages
from oeg_ros.recording import transcript
from oeg_ros.resources import demo_dir
from oeg_ros.ros.common import JsonNode, Worker, main_for
from oeg_ros.ros.mock_human_plansys2 import Plansys2Watch

SOURCES = ("oeg", "plansys2")
PLAN_WAIT_S = 2.0  # a /plan overtaken by its steps is already queued or about to be taken


class MockHuman(JsonNode):
    """Observe the plan with an own human model; report surprises."""

    def __init__(self, oracle: Oracle | None = None, **kwargs: Any) -> None:
        super().__init__("mock_human", **kwargs)
        self._given_oracle = oracle
        self.summaries: list[dict[str, Any]] = []
        self._plans: dict[str, dict[str, Any]] = {}
        self.worker: Worker | None = None

    def configure(self) -> None:
        """Read the parameters and the human model; open /human/feedback."""
        d = demo_dir()
        hd = self.param("human_domain", str(d / "demo_human_domain.pddl"), "PDDL domain of this human's model")
        hp = self.param("human_problem", "", "PDDL problem of this human's model (empty: the robot's)")
        rd = self.param("robot_domain", str(d / "demo_robot_domain.pddl"),
                        "robot domain: gives the vocabulary explanations use")
        rp = self.param("robot_problem", str(d / "demo_problem.pddl"), "robot problem")
        planner = self.param("planner", PLANNERS[0], f"optimal planner: {' or '.join(PLANNERS)}")
        timeout = self.param("planner_timeout_s", 60.0, "seconds per planner call")
        mode = self.param("explicability", MODES[0], f"{' or '.join(MODES)} (docs/semantics.md)")
        self.transcript = self.param("transcript", False, "print the person's view on stdout")
        follow = self.param("follow_run", "", "executor run to follow (the run id of its plan_ids); empty: the "
                            "run of the first plan seen; '*': any run")
        self.explanation_wait = self.param("explanation_wait_s", 10.0,
                                           "longest wait for a message another one overtook (e.g. the "
                                           "explanation the executor says was given for a step)")
        if mode not in MODES:
            raise UsageError(f"explicability must be one of {', '.join(MODES)}, not {mode!r}")
        self.source = self.param("source", "oeg", "whose executor to watch: oeg (rover_executor's /plan, "
                                 "/plan_step) or plansys2 (PlanSys2's executing_plan, action_execution_info)")
        if self.source not in SOURCES:
            raise UsageError(f"source must be one of {', '.join(SOURCES)}, not {self.source!r}")
        robot, human = api.load_pair(rd, rp, hd, hp or None)
        # PlanSys2's plans need not be optimal in M^R: judge them with the robot's regrets.
        self.observer = Observer(human, self._given_oracle or api.make_oracle(planner, timeout), mode, follow,
                                 robot=robot if self.source == "plansys2" else None)
        self.pub_feedback = self.json_publisher("/human/feedback")

    def activate(self) -> None:
        """Start watching: subscribe (the latched plan and explanations arrive now) and start the worker."""
        if self.worker is not None:
            return
        worker = self.worker = Worker(self, "mock-human-worker")
        # /explanation first: when both are ready, an explanation is taken before the step it precedes.
        self.json_subscription("/explanation", lambda p: worker.put("/explanation", self._explanation, p))
        if self.source == "plansys2":
            self.plansys2 = Plansys2Watch(self)
        else:
            self.json_subscription("/plan", lambda p: worker.put("/plan", self._plan, p))
            self.json_subscription("/plan_step", self.on_step)
        self.json_subscription("/human_model/update", lambda p: worker.put("/human_model/update", self._update, p))

    def close(self) -> None:
        if self.worker is not None:
            self.worker.stop()

    def say(self, line: str) -> None:
        if self.transcript:
            print(line, flush=True)

    def on_step(self, payload: dict[str, Any]) -> None:
        if payload["status"] != "PENDING" and self.worker is not None:
            self.worker.put("/plan_step", self._step, payload)

    # -- worker jobs -----------------------------------------------------------------
    def _plan(self, payload: dict[str, Any]) -> None:
        plan_id, prefix, steps = messages.plan_from_payload(payload)
        try:
            self.observer.offer(plan_id, prefix, steps)
        finally:
            self._count_evicted()
        # Only what a transcript line needs, for the plans still offered.
        self._plans = {k: v for k, v in self._plans.items() if k in self.observer.offered}
        self._plans[plan_id] = {"cost": payload["cost"], "reason": payload.get("reason", "")}

    def _count_evicted(self) -> None:
        self.diag.set_count("evicted", self.observer.evicted)

    def _explanation(self, payload: dict[str, Any]) -> None:
        if messages.is_answer(payload):
            self.say(transcript.answer_line(payload["sentence"]))  # an answer to a "Why?": it teaches nothing new
            return
        changes = messages.changes_from_json(payload["changes"])
        note = {"sentence": payload["sentence"], "minimal": payload["minimal"], "reason": payload.get("reason", "")}
        try:
            self.observer.receive(payload["plan_id"], payload["step"]["index"], changes, note,
                                  late=bool(payload.get("late")))
        finally:
            self._count_evicted()

    def _update(self, payload: dict[str, Any]) -> None:
        fresh = self.observer.learn(messages.changes_from_json(payload["changes"]))
        self.say(transcript.learned_line(len(fresh)))

    def _tell(self, notes: list[Any]) -> None:
        for note in notes:
            self.say(transcript.note_line(note))

    def _step(self, payload: dict[str, Any]) -> None:
        obs = self.observer
        plan_id, index, status = payload["plan_id"], payload["step"]["index"], payload["status"]
        if obs.follows(plan_id) and not obs.is_stale(plan_id) and not obs.knows(plan_id):
            self._await(lambda: obs.knows(plan_id), "/plan", PLAN_WAIT_S)  # the plan message may be overtaken
        was = obs.plan_id
        notes = obs.switch(plan_id)
        if obs.plan_id != was:
            self.say(transcript.plan_line(plan_id, len(obs.steps), self._plans.pop(plan_id, {})))
        self._tell(notes)
        step = obs.step(index)
        if status == "EXECUTING":
            obs.check_turn(plan_id, index)  # each step once, in order
            # Wait for the explanation the step was cleared with (its changes, when the executor
            # says them): another node's explanation for the step must not stand in for it.
            said = messages.changes_from_json(payload.get("changes", []))
            if payload.get("explained") and not obs.has_received(plan_id, index, said):
                self._await(lambda: obs.has_received(plan_id, index, said), "/explanation", self.explanation_wait)
            self._tell(obs.due(plan_id, index))
            try:
                verdict: bool | None = obs.judge(plan_id, index)
            except PlannerError as err:
                verdict = None
                self.get_logger().warning(f"cannot judge step {index}: {err}")
            self.pub_feedback({"kind": "verdict", "plan_id": plan_id, "step": payload["step"],
                               "explicable": verdict})
            if step is not None:
                try:
                    obs.predict(plan_id, index)  # the human-study measure, after the verdict is out
                except PlannerError as err:
                    obs.could_not_predict()
                    self.get_logger().warning(f"cannot predict the plan at step {index}: {err}")
            self.say(transcript.step_line(index, step.text() if step is not None else "done", verdict))
        elif status == "FAILED":
            self.say(transcript.failed_line(index, payload.get("message", "")))
        elif status == "SUCCEEDED" and step is None:
            obs.check_end(plan_id)
            summary = obs.summary()
            self.summaries.append(summary)
            self.pub_feedback(summary)
            self.say(prediction_line(summary))  # before the summary line, which ends the demo
            self.say(summary_line(summary))

    def _await(self, done: Callable[[], bool], topic: str, wait: float, *more: str) -> None:
        """Run jobs of ``topic`` (and ``more``) out of turn until ``done()`` (bounded); the others keep their order."""
        worker = self.worker
        assert worker is not None  # jobs run on it, so it exists
        deadline = time.monotonic() + wait
        held = []
        while not done() and time.monotonic() < deadline:
            job = worker.get(timeout=max(0.0, deadline - time.monotonic()))
            if job is None:
                break
            if job[0] == topic or job[0] in more:
                self.guard(job[0], job[1], *job[2])
            else:
                held.append(job)
        worker.hold(held)
        if not done():
            self.get_logger().warning(f"waited {wait:g} s for a message on {topic} in vain")


def main(argv: list[str] | None = None) -> int:
    return main_for(MockHuman, "mock_human", argv)


if __name__ == "__main__":
    sys.exit(main())
