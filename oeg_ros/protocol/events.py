"""An executor's trace as sentences for the person: which events to tell, when, and never twice.

PlanSys2's executor publishes why it does what it does as a stream of
plansys2_msgs/ExecutionEvent (PLAN_START, WAIT, PERFORM, START, END, SHIFT,
FAILURE, VIOLATION, REPLAN, PLAN_END), each with a ``detail`` and a
``sequence`` that numbers the events of one executor. A :class:`TraceFollower`
turns them, with the failures that ``action_execution_info`` reports, into
:class:`Told` narrations: a failure and its reason, a replan and what it
changes, a wait longer than a threshold and what it waits for, a shift and
why. The rest (a performer taking an action, its start and end, the plan's
own start and end) is what the steps already show, and is not told.

Never twice: a told event is known by its sequence and stamp (an executor
started again numbers from 1 again, at a later stamp), and says both on
/explanation. The trace is transient local: a node that starts (or starts
again) mid-plan gets up to 1000 events from before its start. Those are not
told: the node before it told them, or they are old news to a person who
just started listening; what a node hears on /explanation while the writer
that told it is still up is not told again either (:meth:`TraceFollower.learn`).
Without a trace (a PlanSys2
older than the trace) a failure is told from ``action_execution_info``
alone; with one, that report waits ``trace_wait_s`` for the trace's word on
the same failure, which says why, in whichever order the two topics arrive.
Nothing here blocks: :meth:`TraceFollower.poll` is called from a timer, and
no narration ever waits for a planner or holds a clearance back.
"""

from __future__ import annotations

import threading
from collections import OrderedDict, deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from oeg_ros.core.model import Step
from oeg_ros.protocol.event_words import EventWords
from oeg_ros.protocol.messages import MessageError, step_json
from oeg_ros.protocol.plansys2 import parse_action

MAX_KEYS = 5000  # told events remembered (sequence, stamp); older ones cannot come again from a depth-1000 trace
MAX_PENDING = 1000  # waits and reports held at once
NS = 1_000_000_000


class EventType(IntEnum):
    """plansys2_msgs/ExecutionEvent type constants."""

    PLAN_START = 1
    WAIT = 2
    PERFORM = 3
    START = 4
    END = 5
    SHIFT = 6
    FAILURE = 7
    VIOLATION = 8
    REPLAN = 9
    PLAN_END = 10


@dataclass(frozen=True)
class TraceEvent:
    """One plansys2_msgs/ExecutionEvent (``stamp_ns``: its stamp in nanoseconds)."""

    type: EventType
    sequence: int
    stamp_ns: int
    plan_time: float = 0.0
    action: str = ""
    planned_time: float = 0.0
    shift: float = 0.0
    detail: str = ""

    @property
    def key(self) -> tuple[int, int]:
        return (self.sequence, self.stamp_ns)


def trace_event(kind: int, sequence: int, stamp_ns: int, plan_time: float = 0.0, action: str = "",
                planned_time: float = 0.0, shift: float = 0.0, detail: str = "") -> TraceEvent:
    """Check and convert an ExecutionEvent's fields; MessageError naming what is wrong."""
    try:
        t = EventType(kind)
    except ValueError:
        raise MessageError(f"ExecutionEvent type {kind} is not one of PlanSys2's (1-10)") from None
    if sequence < 0 or stamp_ns < 0:
        raise MessageError(f"ExecutionEvent {sequence} has a negative sequence or stamp")
    return TraceEvent(t, int(sequence), int(stamp_ns), float(plan_time), str(action), float(planned_time),
                      float(shift), str(detail))


def step_of(action_id: str) -> Step | None:
    """The step of a PlanSys2 action id ``"(move r1 a b):3000"``; None for the plan's own events."""
    if not action_id:
        return None
    text = action_id[: action_id.rfind(")") + 1] if ")" in action_id else action_id
    return parse_action(text)


@dataclass(frozen=True)
class Told:
    """One event, told: the /explanation payload of kind ``event``."""

    event: str  # "failure" | "replan" | "wait" | "shift" | "violation"
    sentence: str
    plan_id: str
    index: int | None = None
    step: Step | None = None
    sequence: int | None = None  # the executor's, when its trace said it
    stamp_ns: int | None = None
    source: str = "plansys2"

    def payload(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": "event", "event": self.event, "plan_id": self.plan_id,
                               "sentence": self.sentence, "source": self.source}
        if self.index is not None:
            out["step"] = step_json(self.index, self.step)
        if self.sequence is not None and self.stamp_ns is not None:
            out["sequence"] = self.sequence
            out["stamp"] = {"sec": self.stamp_ns // NS, "nanosec": self.stamp_ns % NS}
        return out


def told_key(payload: Mapping[str, Any]) -> tuple[Any, ...]:
    """What a told event is known by: the trace's (sequence, stamp), else its plan, step and kind."""
    if "sequence" in payload:
        stamp = payload["stamp"]
        return ("trace", int(payload["sequence"]), int(stamp["sec"]) * NS + int(stamp["nanosec"]))
    index = payload["step"]["index"] if "step" in payload else None
    return (payload["source"], payload["plan_id"], index, payload["event"])


class Keys:
    """A bounded set of told keys (the oldest are forgotten first)."""

    def __init__(self, limit: int = MAX_KEYS) -> None:
        self._set: set[tuple[Any, ...]] = set()
        self._order: deque[tuple[Any, ...]] = deque()
        self.limit = limit

    def __contains__(self, key: object) -> bool:
        return key in self._set

    def add(self, key: tuple[Any, ...]) -> None:
        if key in self._set:
            return
        self._set.add(key)
        self._order.append(key)
        while len(self._order) > self.limit:
            self._set.discard(self._order.popleft())


# Where an action id is in the plan being followed: (plan_id, index, step), or None.
Locate = Callable[[str], "tuple[str, int, Step] | None"]


class TraceFollower:
    """PlanSys2's trace and failure reports -> :class:`Told` narrations; thread-safe, no ROS."""

    def __init__(self, words: EventWords, locate: Locate, started_ns: int, wait_s: float = 2.0,
                 shift_s: float = 1.0, trace_wait_s: float = 2.0, max_age_s: float = 60.0) -> None:
        self.words, self.locate = words, locate
        self.started_ns = started_ns
        self.wait_ns, self.shift_s = int(wait_s * NS), shift_s
        self.trace_wait_ns, self.max_age_ns = int(trace_wait_s * NS), int(max_age_s * NS)
        self.told = Keys()
        self.live = False  # a trace was heard: failure reports wait for its word
        self.stale = 0  # events too old to tell when they came
        self.before_start = 0  # events of the trace's history, from before this follower started
        self._lock = threading.Lock()
        self._waits: OrderedDict[str, TraceEvent] = OrderedDict()  # action id -> its WAIT, not ended
        self._progress: OrderedDict[str, int] = OrderedDict()  # action id -> stamp it went on (out of order)
        self._reports: OrderedDict[tuple[str, int], tuple[int, Step | None, str]] = OrderedDict()
        self._failed: Keys = Keys()  # (plan_id, index) whose failure was told
        self._trigger: TraceEvent | None = None  # REPLAN, or PLAN_START after a failed end: the next plan's
        self._ended = ""  # how the last plan ended (PLAN_END's detail)
        self._failures: dict[str, list[Step | None]] = {}  # plan_id -> the steps whose failure was told
        self.current_plan = ""

    # -- what was said before -------------------------------------------------------------------
    def learn(self, payload: Mapping[str, Any]) -> None:
        """Take a told event heard on /explanation (ours, from before a restart): it is not told again."""
        # Only the trace's keys: plan ids start again with the node (plansys2-1...), and what was
        # told without a trace cannot come again (action_execution_info is volatile, and a replan
        # is told only against a plan this node followed itself).
        if "sequence" in payload:
            with self._lock:
                self.told.add(told_key(payload))

    # -- input ------------------------------------------------------------------------------------
    def take(self, event: TraceEvent, now_ns: int) -> list[Told]:
        """One ExecutionEvent; return what to tell now."""
        with self._lock:
            self.live = True
            if ("trace", *event.key) in self.told:
                return []  # told before (a restart; the trace's history delivered it again)
            if event.stamp_ns < self.started_ns:
                self.before_start += 1  # the trace's history: told before us, or old news
                return []
            return self._handle(event, now_ns) + self._due(now_ns)

    def report_failed(self, plan_id: str, index: int, step: Step | None, message: str, now_ns: int) -> list[Told]:
        """action_execution_info said FAILED: told now without a trace, else after trace_wait_s unless it spoke."""
        with self._lock:
            if (plan_id, index) in self._failed:
                return []
            if not self.live:
                return [self._failure(plan_id, index, step, message, None)]
            self._reports[(plan_id, index)] = (now_ns + self.trace_wait_ns, step, message)
            while len(self._reports) > MAX_PENDING:
                self._reports.popitem(last=False)
            return []

    def new_plan(self, plan_id: str, old_left: Sequence[Step] | None, steps: Sequence[Step]) -> list[Told]:
        """A new plan is followed; ``old_left``: what the plan it replaces still had to do (None: none known)."""
        with self._lock:
            old, self.current_plan = self.current_plan, plan_id
            trigger, self._trigger = self._trigger, None
            failed = self._failures.pop(old, ())
            self._failures.clear()  # bounded: only the plan followed now can fail next
            if old_left is None:
                return []  # nothing known to compare with (e.g. the first plan after a start)
            key = trigger.key if trigger is not None else None
            if key is not None and ("trace", *key) in self.told:
                return []
            why = f"I could not {self.words.step(failed[-1])}" if failed else ""
            told = Told("replan", self.words.replan(old_left, steps, why), plan_id, 0, steps[0] if steps else None,
                        *(key if key is not None else (None, None)))
            self._tell(told)
            return [told]

    def poll(self, now_ns: int) -> list[Told]:
        """What has become due with time: long waits, failure reports the trace left alone."""
        with self._lock:
            return self._due(now_ns)

    # -- the rules ----------------------------------------------------------------------------------
    def _tell(self, told: Told) -> None:
        if told.sequence is not None and told.stamp_ns is not None:
            self.told.add(("trace", told.sequence, told.stamp_ns))
        else:
            self.told.add(told_key(told.payload()))
        if told.event == "failure" and told.index is not None:
            self._failed.add((told.plan_id, told.index))
            self._failures.setdefault(told.plan_id, []).append(told.step)

    def _where(self, action: str) -> tuple[str, int | None, Step | None]:
        found = self.locate(action)
        if found is not None:
            return found
        try:
            return self.current_plan or "plansys2", None, step_of(action)
        except MessageError:
            return self.current_plan or "plansys2", None, None

    def _failure(self, plan_id: str, index: int | None, step: Step | None, why: str,
                 event: TraceEvent | None) -> Told:
        told = Told("failure", self.words.failure(step, why), plan_id, index, step,
                    event.sequence if event else None, event.stamp_ns if event else None)
        self._tell(told)
        return told

    def _handle(self, event: TraceEvent, now_ns: int) -> list[Told]:
        if now_ns - event.stamp_ns > self.max_age_ns:
            self.stale += 1
            return []
        t = event.type
        if t is EventType.WAIT and event.action:
            went_on = self._progress.pop(event.action, None)
            if went_on is not None and went_on >= event.stamp_ns:  # its start came first (out of order)
                return self._waited(event, went_on)
            self._waits[event.action] = event
            while len(self._waits) > MAX_PENDING:
                self._waits.popitem(last=False)
            return []
        if t in (EventType.PERFORM, EventType.START, EventType.END, EventType.FAILURE) and event.action:
            wait = self._waits.pop(event.action, None)
            out = self._waited(wait, event.stamp_ns) if wait is not None else []
            if wait is None:
                self._progress[event.action] = event.stamp_ns
                while len(self._progress) > MAX_PENDING:
                    self._progress.popitem(last=False)
            if t is EventType.FAILURE:
                plan_id, index, step = self._where(event.action)
                if index is not None:
                    self._reports.pop((plan_id, index), None)  # the trace said it: the report's word is not needed
                if index is None or (plan_id, index) not in self._failed:
                    out.append(self._failure(plan_id, index, step, event.detail, event))
            return out
        if t is EventType.SHIFT and event.shift >= self.shift_s:
            told = Told("shift", self.words.shift(event.shift, event.detail), self.current_plan or "plansys2",
                        sequence=event.sequence, stamp_ns=event.stamp_ns)
            self._tell(told)
            return [told]
        if t is EventType.VIOLATION:
            told = Told("violation", self.words.violation(event.detail), self.current_plan or "plansys2",
                        sequence=event.sequence, stamp_ns=event.stamp_ns)
            self._tell(told)
            return [told]
        if t is EventType.REPLAN or (t is EventType.PLAN_START and self._ended not in ("", "succeeded")):
            self._trigger = event  # told with the new plan, which says what changes
        if t is EventType.PLAN_END:
            self._ended = event.detail or "ended"
        elif t is EventType.PLAN_START:
            self._ended = ""
        return []

    def _waited(self, wait: TraceEvent, until_ns: int, ongoing: bool = False) -> list[Told]:
        if until_ns - wait.stamp_ns < self.wait_ns or ("trace", *wait.key) in self.told:
            return []
        plan_id, index, step = self._where(wait.action)
        text = self.words.wait(step, (until_ns - wait.stamp_ns) / NS, wait.detail, ongoing)
        told = Told("wait", text, plan_id, index, step, wait.sequence, wait.stamp_ns)
        self._tell(told)
        return [told]

    def _due(self, now_ns: int) -> list[Told]:
        out: list[Told] = []
        for wait in list(self._waits.values()):
            if now_ns - wait.stamp_ns >= self.wait_ns and ("trace", *wait.key) not in self.told:
                out += self._waited(wait, now_ns, ongoing=True)  # still waiting: told once, with the wait so far
        for (plan_id, index), (deadline, step, message) in list(self._reports.items()):
            if now_ns >= deadline:
                del self._reports[(plan_id, index)]
                if (plan_id, index) not in self._failed:
                    out.append(self._failure(plan_id, index, step, message, None))
        return out


class OegEvents:
    """rover_executor's failures and replans (/plan_step FAILED, a /plan that replaces another) as Told.

    The oeg executor has no trace: its /plan_step says what failed and why
    (``message``), its /plan what it replaces and why (``reason``). A replan is
    told only against a plan this node saw run itself (a node started again
    gets the latest /plan latched, and must not tell it again); told keys
    from the latched /explanation (:meth:`learn`) cover the rest. Not
    thread-safe: the explainer's callbacks call it, one at a time.
    """

    def __init__(self, words: EventWords) -> None:
        self.words = words
        self.told = Keys()
        self._plans: OrderedDict[str, tuple[int, tuple[Step, ...]]] = OrderedDict()  # plan_id -> (len(prefix), steps)
        self._ran: Keys = Keys()  # plans seen running here
        self._failed: dict[str, Step | None] = {}  # plan_id -> its failed step

    def learn(self, payload: Mapping[str, Any]) -> None:
        if payload.get("source") == "oeg":
            self.told.add(told_key(payload))

    def _tell(self, told: Told) -> list[Told]:
        key = told_key(told.payload())
        if key in self.told:
            return []
        self.told.add(key)
        return [told]

    def step(self, plan_id: str, index: int, step: Step | None, status: str, message: str = "") -> list[Told]:
        """One /plan_step status; a FAILED step is told with its message."""
        if status in ("EXECUTING", "SUCCEEDED", "FAILED"):
            self._ran.add((plan_id,))
        if status != "FAILED":
            return []
        self._failed[plan_id] = step
        while len(self._failed) > 2:
            del self._failed[next(iter(self._failed))]
        return self._tell(Told("failure", self.words.failure(step, message), plan_id, index, step, source="oeg"))

    def plan(self, plan_id: str, prefix: Sequence[Step], steps: Sequence[Step], replaces: str | None) -> list[Told]:
        """A /plan; when it replaces a plan seen running here, tell what it changes."""
        old = self._plans.get(replaces) if replaces else None
        self._plans[plan_id] = (len(prefix), tuple(steps))
        while len(self._plans) > 2:
            self._plans.popitem(last=False)
        if old is None or replaces is None or (replaces,) not in self._ran:
            return []
        done = len(prefix) - old[0]
        why = f"I could not {self.words.step(self._failed[replaces])}" if replaces in self._failed else ""
        text = self.words.replan(old[1][max(done, 0):], steps, why)
        return self._tell(Told("replan", text, plan_id, 0, steps[0] if steps else None, source="oeg"))
