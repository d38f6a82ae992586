"""The mock human's view of PlanSys2's executor: its plans and progress as the step payloads it judges.

With ``source:=plansys2`` the mock human watches the robot through
PlanSys2's own topics (executing_plan, action_execution_info), not through
the explainer, and names plans as the bridge does (one
:class:`oeg_ros.protocol.plansys2.Follower` each). PlanSys2 waits for
nobody, so a step is judged when it starts, whatever has been heard by then.
Before the end of a plan is judged, it takes in everything the explainer
says it published for that plan (its /explainer/status), late explanations
included: a late one is counted, never lost.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from oeg_ros.core.errors import OegError
from oeg_ros.core.model import Step
from oeg_ros.core.narration import Narrator
from oeg_ros.human.observer import Observer
from oeg_ros.protocol import messages
from oeg_ros.protocol.plansys2 import Event, Follower, Item
from oeg_ros.protocol.tracking import is_older
from oeg_ros.ros import plansys2 as ps2  # PlanSys2's topic names and QoS: ps2.EXECUTING_PLAN, ...
from oeg_ros.ros.common import Worker
from oeg_ros.ros.plansys2 import items_of, msg_types, report_of

MAX_HANDLED = 20000  # explainer statuses kept (steps of the current and newer plans)


class Watcher(Protocol):
    """What the watch needs of the mock human node (kept apart so the two modules do not import each other)."""

    observer: Observer
    worker: Worker | None
    explanation_wait: float
    narrator: Narrator

    def guard(self, topic: str, fn: Callable[..., None], *args: Any) -> None: ...
    def create_subscription(self, *args: Any, **kwargs: Any) -> Any: ...
    def json_subscription(self, topic: str, handler: Callable[[dict[str, Any]], None]) -> None: ...
    def _plan(self, payload: dict[str, Any]) -> None: ...
    def _step(self, payload: dict[str, Any]) -> None: ...
    def _await(self, done: Callable[[], bool], topic: str, wait: float, *more: str) -> None: ...


class Plansys2Watch:
    """Subscribe to PlanSys2's topics for ``node`` and feed its worker the same jobs /plan and /plan_step would."""

    def __init__(self, node: Watcher) -> None:
        self.node = node
        Plan, _, Info = msg_types()
        self.follower = Follower()
        self.steps: dict[str, tuple[Step, ...]] = {}
        self.handled: dict[tuple[str, int], dict[str, Any]] = {}  # the explainer's word on each step
        node.create_subscription(Plan, ps2.EXECUTING_PLAN, self.on_plan, ps2.EXECUTING_PLAN_QOS)
        node.create_subscription(Info, ps2.ACTION_EXECUTION_INFO, self.on_info, ps2.ACTION_EXECUTION_INFO_QOS)
        node.json_subscription("/explainer/status",
                               lambda p: self._worker().put("/explainer/status", self._status, p))

    def _worker(self) -> Worker:
        worker = self.node.worker
        assert worker is not None  # the watch is made when the node activates, after its worker
        return worker

    # -- callbacks ------------------------------------------------------------------------
    def on_plan(self, msg: Any) -> None:
        self.node.guard(ps2.EXECUTING_PLAN, self._adopt, items_of(msg))

    def _adopt(self, items: list[Item]) -> None:
        new = self.follower.plan(items)
        if new is None:
            return
        try:
            cost = sum(self.node.observer.human.action(step.action).cost for step in new.steps)
        except OegError:
            cost = 0  # an action the human model lacks: the judge will say so; the cost is for the transcript
        # Only the newest plan's steps are kept: memory stays bounded over many replans.
        self.steps = {new.plan_id: new.steps}
        self._prune()
        self._worker().put("/plan", self.node._plan, messages.plan_payload(new.plan_id, new.steps, cost, new.prefix,
                                                                   words=self.node.narrator.action_phrase))

    def on_info(self, msg: Any) -> None:
        self.node.guard(ps2.ACTION_EXECUTION_INFO, self._report, *report_of(msg))

    def _report(self, full_name: str, action: str, args: list[str], status: int, message: str) -> None:
        for event in self.follower.report(full_name, action, args, status, message):
            self._worker().put("/plan_step", self._event, event)

    # -- worker jobs --------------------------------------------------------------------------
    def _status(self, payload: dict[str, Any]) -> None:
        # The explainer's word may come before PlanSys2's plan reaches us (two publishers, no order
        # between them): keep it unless it is about a plan already replaced.
        current = self.follower.plan_id
        if current is not None and is_older(payload["plan_id"], current):
            return
        self.handled[(payload["plan_id"], payload["index"])] = payload
        self._prune()

    def _prune(self) -> None:
        current = self.follower.plan_id
        if current is not None:
            self.handled = {k: v for k, v in self.handled.items() if not is_older(k[0], current)}
        while len(self.handled) > MAX_HANDLED:  # bounded even if plans never finish
            del self.handled[next(iter(self.handled))]

    def _explained(self, plan_id: str, index: int) -> bool:
        status = self.handled.get((plan_id, index))
        return bool(status and status["changes"])

    def _all_heard(self, plan_id: str, n: int) -> bool:
        obs = self.node.observer
        return all((plan_id, i) in self.handled for i in range(n + 1)) and all(
            obs.has_received(plan_id, i) for i in range(n + 1) if self._explained(plan_id, i)
        )

    def _event(self, event: Event) -> None:
        steps = self.steps.get(event.plan_id)
        if steps is None:
            return  # a plan already replaced
        step = steps[event.index] if event.index < len(steps) else None
        base = {"plan_id": event.plan_id, "step": messages.step_json(event.index, step)}
        node = self.node
        if event.kind == "started":
            node._step({**base, "status": "EXECUTING", "explained": self._explained(event.plan_id, event.index)})
        elif event.kind in ("failed", "cancelled"):
            node._step({**base, "status": "FAILED", "message": event.message or event.kind})
        elif event.kind == "done":
            n = event.index
            node._await(lambda: self._all_heard(event.plan_id, n), "/explainer/status", node.explanation_wait,
                        "/explanation")
            node._step({**base, "status": "EXECUTING", "explained": self._explained(event.plan_id, n)})
            node._step({**base, "status": "SUCCEEDED"})
