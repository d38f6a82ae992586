"""Following PlanSys2's executor, free of ROS: its plans become steps, its progress reports become events.

PlanSys2's executor publishes the plan it runs on ``executing_plan``
(plansys2_msgs/Plan: items of start time, ``"(move r2d2 wp1 wp2)"``,
duration) and, once a second and for every action of that plan, an
ActionExecutionInfo on ``action_execution_info``, keyed by
``action_full_name`` = the action text + ":" + its start time in ms. It waits
for nobody. A :class:`Follower` turns those into the explainer's view: plans
with plan ids and the executed prefix, and one event per step that starts,
succeeds or fails, and when the whole plan is done.

Both the bridge and the mock human follow the executor with a Follower, so
they name plans alike: ``plansys2-<n>`` for the n-th non-empty plan seen
(``executing_plan`` is transient-local, so a late joiner sees the same
sequence, up to PlanSys2's history depth of 100).
"""

from __future__ import annotations

import struct
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum

from oeg_ros.core.explicability import Quality, plan_quality
from oeg_ros.core.model import Step, forced_states, parse_atom
from oeg_ros.protocol.messages import MessageError, plan_id_for
from oeg_ros.protocol.session import Session

RUN = "plansys2"


class Status(IntEnum):
    """plansys2_msgs/ActionExecutionInfo status constants."""

    NOT_EXECUTED = 1
    EXECUTING = 2
    FAILED = 3
    SUCCEEDED = 4
    CANCELLED = 5


@dataclass(frozen=True)
class Item:
    """One plansys2_msgs/PlanItem."""

    time: float
    action: str
    duration: float

    @property
    def full_name(self) -> str:
        """PlanSys2's action id: ``BTBuilder::to_action_id(item, 3)``, the start time in ms in float32 arithmetic."""
        ms = struct.unpack("f", struct.pack("f", self.time * 1000.0))[0]
        return f"{self.action}:{int(ms)}"


def parse_action(text: str) -> Step:
    """Return the step of a PlanItem action ``"(move r2d2 wp1 wp2)"``; MessageError if it is not one."""
    try:
        atom = parse_atom(text)
    except ValueError as err:
        raise MessageError(f"PlanSys2 plan item is not an action: {err}") from None
    return Step(atom[0], atom[1:])


def plan_steps(items: Sequence[Item]) -> tuple[tuple[Step, ...], tuple[str, ...]]:
    """Return the plan's steps ordered by start time (ties: message order) and their PlanSys2 ids."""
    ordered = sorted(enumerate(items), key=lambda pair: (pair[1].time, pair[0]))
    return tuple(parse_action(it.action) for _, it in ordered), tuple(it.full_name for _, it in ordered)


@dataclass(frozen=True)
class NewPlan:
    plan_id: str
    prefix: tuple[Step, ...]
    steps: tuple[Step, ...]
    items: tuple[Item, ...]
    # What the plan it replaces had not done (None: no plan before, or it had ended): a replan's change.
    replaced_left: tuple[Step, ...] | None = None


@dataclass(frozen=True)
class Event:
    """A step started, succeeded, failed or was cancelled; ``done``: every step succeeded (index = n)."""

    kind: str  # "started" | "succeeded" | "failed" | "cancelled" | "done"
    plan_id: str
    index: int
    message: str = ""
    # The last step due when the event happened (Follower.frontier then): a
    # next plan may replace this one before a worker gets to the event.
    frontier: int = -1


@dataclass
class _Current:
    plan: NewPlan
    ids: dict[str, int]
    status: list[Status]
    done: bool = False
    succeeded_order: list[int] = field(default_factory=list)


class Follower:
    """The plan PlanSys2 runs and how far it got; thread-safe (callbacks update it, a worker reads it)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._seq = 0
        self._cur: _Current | None = None
        self._executed: list[Step] = []  # every step that succeeded, over all plans: the next plan's prefix
        self.unknown_reports = 0

    @property
    def plan_id(self) -> str | None:
        with self._lock:
            return self._cur.plan.plan_id if self._cur else None

    def plan(self, items: Sequence[Item]) -> NewPlan | None:
        """Adopt a new executing_plan; None for an empty one (the executor stopped or found no plan)."""
        steps, ids = plan_steps(items)  # raises MessageError before anything changes
        with self._lock:
            if not steps:
                self._cur = None
                return None
            self._seq += 1
            ordered = tuple(sorted(items, key=lambda it: it.time))
            old = self._cur
            left = None if old is None or old.done else tuple(
                step for step, status in zip(old.plan.steps, old.status) if status != Status.SUCCEEDED)
            new = NewPlan(plan_id_for(RUN, self._seq), tuple(self._executed), steps, ordered, left)
            self._cur = _Current(new, {name: i for i, name in enumerate(ids)},
                                 [Status.NOT_EXECUTED] * len(steps))
            return new

    def report(self, full_name: str, action: str, args: Sequence[str], status: int, message: str = "") -> list[Event]:
        """Take one ActionExecutionInfo; return the events it makes (none when it repeats what is known)."""
        try:
            new = Status(status)
        except ValueError:
            raise MessageError(f"ActionExecutionInfo status {status} is not one of PlanSys2's") from None
        with self._lock:
            cur = self._cur
            if cur is None:
                return []
            index = cur.ids.get(full_name)
            if index is None:
                # ":0" is PlanSys2's own (INIT) entry; anything else is of another plan.
                if not full_name.startswith(":"):
                    self.unknown_reports += 1
                return []
            step = cur.plan.steps[index]
            if action and (action.lower(), tuple(a.lower() for a in args)) != (step.action, step.args):
                raise MessageError(f"ActionExecutionInfo {full_name} names ({action} {' '.join(args)})")
            old = cur.status[index]
            if new == old or old in (Status.SUCCEEDED, Status.FAILED, Status.CANCELLED):
                return []  # the once-a-second repeat, or a report after the end
            pid = cur.plan.plan_id
            events = []
            if old == Status.NOT_EXECUTED and new != Status.NOT_EXECUTED:
                events.append(Event("started", pid, index))
            cur.status[index] = new
            if new == Status.SUCCEEDED:
                events.append(Event("succeeded", pid, index))
                cur.succeeded_order.append(index)
                self._executed.append(step)
                if all(s == Status.SUCCEEDED for s in cur.status) and not cur.done:
                    cur.done = True
                    events.append(Event("done", pid, len(cur.status)))
            elif new == Status.FAILED:
                events.append(Event("failed", pid, index, message))
            elif new == Status.CANCELLED:
                events.append(Event("cancelled", pid, index, message))
            due = _frontier(cur)
            return [Event(e.kind, e.plan_id, e.index, e.message, due) for e in events]

    def locate(self, full_name: str) -> tuple[str, int, Step] | None:
        """Where PlanSys2's action id is in the plan followed now: (plan_id, index, step), or None."""
        with self._lock:
            cur = self._cur
            index = None if cur is None else cur.ids.get(full_name)
            if cur is None or index is None:
                return None
            return cur.plan.plan_id, index, cur.plan.steps[index]

    def step(self, plan_id: str, index: int) -> Step | None:
        """Step ``index`` of ``plan_id`` if that is the plan followed now (None: the end, or another plan)."""
        with self._lock:
            cur = self._cur
            if cur is None or cur.plan.plan_id != plan_id or not 0 <= index < len(cur.plan.steps):
                return None
            return cur.plan.steps[index]

    def started(self, plan_id: str, index: int) -> bool:
        """Tell whether step ``index`` of ``plan_id`` has started (``n``: the plan is done); True for old plans."""
        with self._lock:
            cur = self._cur
            if cur is None or cur.plan.plan_id != plan_id:
                return True
            if index >= len(cur.status):
                return cur.done
            return cur.status[index] != Status.NOT_EXECUTED

    def frontier(self, plan_id: str) -> int:
        """Return the last step whose explanation is due now (-1: none, ``n``: the end of the plan).

        That is the first step not started yet, and the steps planned to start
        at the same time (a temporal plan runs them together): each e_k goes
        out while the action before a_k runs, not earlier.
        """
        with self._lock:
            cur = self._cur
            if cur is None or cur.plan.plan_id != plan_id:
                return -1
            return _frontier(cur)


def _frontier(cur: _Current) -> int:
    first = next((i for i, s in enumerate(cur.status) if s == Status.NOT_EXECUTED), len(cur.status))
    items = cur.plan.items
    last = first
    while last + 1 < len(items) and items[last + 1].time == items[first].time:
        last += 1
    return last


def quality_of(session: Session) -> Quality | None:
    """How the session's plan, from where it starts, compares with M^R's optimum (None: no plan that fits M^R).

    Another executor's planner need not be optimal, so any plan valid in M^R
    is explained; this says by how much it is not (one h*_R call, which the
    scan's regrets need anyway).
    """
    robot, prefix, steps = session.robot, session.prefix, session.steps
    if session.plan_id is None or session.broken:
        return None
    start = forced_states(robot, prefix)[-1]
    return plan_quality(session.oracle, robot.with_init(start), steps)
