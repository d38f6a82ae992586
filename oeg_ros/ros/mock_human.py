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
from oeg_ros.core.errors import PlannerError
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle
from oeg_ros.human.observer import Observer, prediction_line, summary_line
from oeg_ros.protocol import messages
from oeg_ros.recording import transcript
from oeg_ros.ros.common import JsonNode, Worker, main_for
from oeg_ros.ros.mock_human_plansys2 import Plansys2Watch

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
        par = self.params()
        rd, rp, hd, hp = par["robot_domain"], par["robot_problem"], par["human_domain"], par["human_problem"]
        planner, timeout = par["planner"], par["planner_timeout_s"]
        mode, follow = par["explicability"], par["follow_run"]
        self.transcript = par["transcript"]
        self.explanation_wait = par["explanation_wait_s"]
        self.source = par["source"]
        robot, human = api.load_pair(rd, rp, hd, hp or None)
        # PlanSys2's plan carries no words: the transcript says its steps with the robot's narrator.
        self.narrator = Narrator(robot, api.phrases_for(rd, par["phrases"]))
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
        self._plans[plan_id] = {"cost": payload["cost"], "reason": payload.get("reason", ""),
                                "steps": [{"text": s.get("text", "")} for s in payload["steps"]]}

    def _count_evicted(self) -> None:
        self.diag.set_count("evicted", self.observer.evicted)

    def _explanation(self, payload: dict[str, Any]) -> None:
        if messages.is_answer(payload):
            self.say(transcript.answer_line(payload["sentence"]))
            told = messages.changes_from_json(payload.get("told", ()))  # a why-not may tell differences
            if told and [c for c in told if c not in self.observer.changes]:
                self.say(transcript.learned_line(len(self.observer.learn(told))))
            return
        if messages.is_event(payload):
            self.say(transcript.event_line(payload["sentence"]))  # what the robot did: nothing about its model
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
            self.say(transcript.plan_line(plan_id, len(obs.steps), self._plans.get(plan_id, {})))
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
            text, pddl = transcript.step_text(self._plans.get(plan_id, {}), index, step)
            self.say(transcript.step_line(index, text, verdict, pddl))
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
