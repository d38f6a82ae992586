"""plansys2_executor_sim: a stand-in for PlanSys2's executor, for tests and ``oeg demo --executor plansys2``.

It publishes exactly what PlanSys2's ExecutorNode publishes, with the same
types and QoS: the plan on ``executing_plan`` (transient local), and an
ActionExecutionInfo for every action of the plan (plus PlanSys2's ``:0``
INIT entry) on ``action_execution_info``, once a second and whenever an
action starts or ends. Like PlanSys2 it waits for nobody: each step runs as
soon as the one before it ended. A PlanItem's time is the plan's schedule
(``planned_step_s`` per step); ``step_duration_s`` is how long the
simulation really takes. An injected failure plays PlanSys2's controller
too: it replans from the current state and publishes a new executing_plan.

It also publishes PlanSys2's execution trace (``executor/execution_trace``,
plansys2_msgs/ExecutionEvent, with its QoS), as PlanSys2's ExecutionTrace
does: PLAN_START, then for each action PERFORM, START and END (or FAILURE,
and PLAN_END "failed"), PLAN_END at the end. ``wait_at_step`` makes a step
wait ``wait_s`` for its at start requirements first (WAIT), which starts it
late and shifts the rest of the plan (SHIFT). As with PlanSys2, a failed plan
ends, and the controller's new plan is a new PLAN_START. ``trace:=false``
plays a PlanSys2 from before the trace.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

from builtin_interfaces.msg import Duration, Time

from oeg_ros import api
from oeg_ros.core.errors import UsageError
from oeg_ros.core.model import Step, atom_text, read_plan
from oeg_ros.core.oracle import Oracle
from oeg_ros.protocol.events import NS, EventType
from oeg_ros.protocol.plansys2 import Item, Status
from oeg_ros.ros import plansys2 as ps2  # PlanSys2's topic names and QoS: ps2.EXECUTING_PLAN, ...
from oeg_ros.ros.common import JsonNode, main_for, run_mission
from oeg_ros.ros.plansys2 import msg_types, trace_type

LATE_S = 0.5  # a start this much later than the plan (as already shifted) shifts the rest of it


class SimulatedPlansys2Executor(JsonNode):
    """Run one plan (and the replans after an injected failure), reporting as PlanSys2 does."""

    def __init__(self, oracle: Oracle | None = None, **kwargs: Any) -> None:
        super().__init__("plansys2_executor_sim", **kwargs)
        self._given_oracle = oracle
        self._seq = 0  # the trace numbers its events across plans, as PlanSys2's does
        self._plan_start = self._shift = 0.0
        self.done = threading.Event()
        self.exit_code = 0
        self._lock = threading.Lock()
        self._infos: list[Any] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._mission_guarded, name="mission", daemon=True)

    def configure(self) -> None:
        """Read the parameters, load M^R and compute (or check) the plan; open PlanSys2's topics."""
        par = self.params()
        self.step_duration, self.planned_step = par["step_duration_s"], par["planned_step_s"]
        self.start_delay, self.fail_at_step = par["start_delay_s"], par["fail_at_step"]
        self.min_subscribers, self.discovery_timeout = par["min_subscribers"], par["discovery_timeout_s"]
        self.fail_reason, self.wait_at_step, self.wait_s = par["fail_reason"], par["wait_at_step"], par["wait_s"]
        if self.step_duration < 0 or self.planned_step <= 0 or self.start_delay < 0 or self.wait_s < 0:
            raise UsageError("step_duration_s, start_delay_s and wait_s must be >= 0, planned_step_s > 0")
        self.robot = api.load_pair(par["robot_domain"], par["robot_problem"])[0]
        self.oracle = self._given_oracle or api.make_oracle(par["planner"], par["planner_timeout_s"])
        given = read_plan(par["plan_file"]) if par["plan_file"] else None
        # PlanSys2 runs whatever valid plan its planner found: optimal or not.
        self.steps, _ = api.robot_plan(self.oracle, self.robot, given, allow_suboptimal=True)
        self.Plan, self.PlanItem, self.Info = msg_types()
        self.pub_plan = self.create_publisher(self.Plan, ps2.EXECUTING_PLAN, ps2.EXECUTING_PLAN_QOS)
        self.pub_info = self.create_publisher(self.Info, ps2.ACTION_EXECUTION_INFO, ps2.ACTION_EXECUTION_INFO_QOS)
        self.Event: Any = trace_type() if par["trace"] else None
        self.pub_trace = None if self.Event is None else \
            self.create_publisher(self.Event, ps2.EXECUTION_TRACE, ps2.EXECUTION_TRACE_QOS)
        self.create_timer(1.0, self._publish_infos)  # PlanSys2's executor reports once a second

    def activate(self) -> None:
        """Start the mission (lifecycle activate; main_for brings the node up unless autostart is false)."""
        if not self._thread.is_alive() and not self.done.is_set():
            self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)

    # -- what PlanSys2 publishes ------------------------------------------------------------
    def _items(self, steps: tuple[Step, ...]) -> list[Item]:
        return [Item(i * self.planned_step, step.text(), self.planned_step) for i, step in enumerate(steps)]

    def _stamp(self) -> Time:
        return self.get_clock().now().to_msg()  # type: ignore[no-any-return]

    def _info(self, full_name: str, step: Step | None, duration: float) -> Any:
        info = self.Info(status=int(Status.NOT_EXECUTED), action_full_name=full_name,
                         action=step.action if step else "INIT", arguments=list(step.args) if step else [],
                         completion=0.0, message_status="")
        info.duration = Duration(sec=int(duration), nanosec=int((duration % 1) * 1e9))
        info.start_stamp = info.status_stamp = self._stamp()
        return info

    def _set(self, info: Any, status: Status, completion: float, message: str = "") -> None:
        with self._lock:
            now = self._stamp()
            if status is Status.EXECUTING:
                info.start_stamp = now
            info.status, info.status_stamp, info.completion, info.message_status = int(status), now, completion, message
        self._publish_infos()

    def _publish_infos(self) -> None:
        with self._lock:  # held while publishing: _set must not change a message being sent
            for info in self._infos:
                try:
                    self.pub_info.publish(info)
                except Exception:  # noqa: BLE001 - the context may be shutting down
                    return

    def _trace(self, kind: EventType, action: str = "", detail: str = "", planned_time: float = 0.0) -> None:
        """One ExecutionEvent, as PlanSys2's ExecutionTrace::event makes it."""
        if self.pub_trace is None:
            return
        self._seq += 1
        now = self.get_clock().now().nanoseconds
        msg = self.Event(type=int(kind), sequence=self._seq, plan_time=now / NS - self._plan_start, action=action,
                         planned_time=planned_time, shift=self._shift, detail=detail)
        msg.stamp = Time(sec=now // NS, nanosec=now % NS)
        try:
            self.pub_trace.publish(msg)
        except Exception:  # noqa: BLE001 - the context may be shutting down
            pass

    def _waits_for(self, step: Step) -> str:
        """What the step waits for: its at start requirements that the world does not change by itself."""
        ground = self.robot.ground(step)
        static = {a[0] for a in self.robot.init} - {a[0] for act in self.robot.actions for a in act.add | act.delete}
        wanted = sorted(atom_text(a) for a in ground.pre if a[0] not in static) or sorted(map(atom_text, ground.pre))
        return "its at start requirements: " + " ".join(wanted[:1])

    def _run_step(self, index: int, step: Step, item: Item, info: Any, first: bool) -> bool:
        """Run one step as PlanSys2 would, trace included; False when it failed (injected)."""
        name = item.full_name
        if first and index == self.wait_at_step:
            self._trace(EventType.WAIT, name, self._waits_for(step))
            if self._stop.wait(self.wait_s):
                return True
        self._trace(EventType.PERFORM, name, f"{step.action}_performer (simulated)")
        self._set(info, Status.EXECUTING, 0.0)
        self._trace(EventType.START, name, planned_time=item.time)
        late = time.time() - self._plan_start - item.time - self._shift
        if late >= LATE_S:
            self._shift += late
            self._trace(EventType.SHIFT, detail=f"{name} started {late:.1f} s late")
        if self._stop.wait(self.step_duration):
            return True
        if first and index == self.fail_at_step:
            self._set(info, Status.FAILED, 0.5, "injected failure")
            self._trace(EventType.FAILURE, name, self.fail_reason)
            self._trace(EventType.PLAN_END, detail="failed")
            self.get_logger().warning(f"step {index} {step.text()} failed (injected); replanning")
            return False
        self._trace(EventType.END, name, planned_time=item.time + item.duration)
        return True

    # -- the mission ---------------------------------------------------------------------------
    def _wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.discovery_timeout
        while (self.pub_info.get_subscription_count() < self.min_subscribers
               and time.monotonic() < deadline and not self._stop.wait(0.05)):
            pass

    def _mission_guarded(self) -> None:
        run_mission(self, self._mission, self._stop, self.done)

    def _mission(self) -> None:
        state = self.robot.init
        steps, failed_once = self.steps, False
        self._wait_for_subscribers()
        while not self._stop.is_set():
            items = self._items(steps)
            init = self._info(":0", None, 0.0)
            init.status = int(Status.SUCCEEDED)
            infos = [self._info(it.full_name, step, it.duration) for it, step in zip(items, steps)]
            with self._lock:
                self._infos = [init, *infos]
            self.pub_plan.publish(self.Plan(items=[self.PlanItem(time=it.time, action=it.action,
                                                                 duration=it.duration) for it in items]))
            self.get_logger().info(f"executing plan of {len(steps)} steps")
            if self._stop.wait(self.start_delay):
                return
            self._plan_start, self._shift = time.time(), 0.0
            self._trace(EventType.PLAN_START, detail=f"each action as soon as it can, {len(steps)} actions, "
                        "simulated")
            failed = None
            for index, (step, item, info) in enumerate(zip(steps, items, infos)):
                ok = self._run_step(index, step, item, info, first=not failed_once)
                if self._stop.is_set():
                    return
                if not ok:
                    failed_once, failed = True, index
                    break
                state = self.robot.ground(step).apply(state)
                self._set(info, Status.SUCCEEDED, 1.0)
            if failed is None:
                self._trace(EventType.PLAN_END, detail="succeeded")
                self.get_logger().info("plan succeeded")
                return
            steps, _ = api.robot_plan(self.oracle, self.robot.with_init(state), None)


def main(argv: list[str] | None = None) -> int:
    return main_for(SimulatedPlansys2Executor, "plansys2_executor_sim", argv)


if __name__ == "__main__":
    sys.exit(main())
