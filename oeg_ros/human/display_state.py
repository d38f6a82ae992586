"""What the live display shows, built from the topics' payloads (no ROS, no web server).

Each step of the plan carries ``text``, the step in words (what the
narration calls it), and keeps its PDDL ``action`` and ``args`` for the
page's detail line.

The display node hands every payload it receives to :meth:`DisplayState.ingest`,
which returns the events to push to the browsers (in order) and keeps a
snapshot for a browser that connects late. It owns one guarantee of its
own: an explanation is shown before its step is marked running. The
executor publishes EXECUTING only after the explainer's clearance, but the
two topics may arrive here in either order; an EXECUTING that says
``explained`` is held until its explanation arrives (or :meth:`release`
gives up on it after a bounded wait).

Memory stays bounded: the history keeps the last :data:`HISTORY` entries and
only the current plan's steps are kept.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

from oeg_ros.core.narration import words
from oeg_ros.protocol.messages import is_answer, is_event

HISTORY = 500
"""Explanations, answers, the executor's events and verdicts kept for late-joining browsers."""

Event = dict[str, Any]


def speech_key(payload: dict[str, Any]) -> str:
    """What a spoken /explanation payload is known by (its WAV file's name): its plan and step, or its event."""
    if is_event(payload):
        which = payload.get("sequence", payload["step"]["index"] if "step" in payload else "plan")
        return f"{payload['plan_id']}-{payload['event']}-{which}"
    return f"{payload['plan_id']}-{payload['step']['index']}"


def step_words(step: dict[str, Any]) -> str:
    """A step in words: the ``text`` /plan gives it (the robot's narrator), else its name and objects as words."""
    if step.get("text"):
        return str(step["text"])
    return " ".join([words(step["action"]), *step["args"]])


class DisplayState:
    """The plan, each step's status and verdict, the explanations and answers so far."""

    def __init__(self, clock: Callable[[], float] = time.monotonic, hold_s: float = 5.0) -> None:
        self.clock = clock
        self.hold_s = hold_s
        self.plan_id: str | None = None
        self.steps: list[dict[str, Any]] = []
        self.status: dict[int, str] = {}
        self.verdicts: dict[int, bool | None] = {}
        self.explained: dict[tuple[str, int], str] = {}  # (plan_id, index) -> sentence
        self.history: deque[Event] = deque(maxlen=HISTORY)
        self.summary: dict[str, Any] | None = None
        self._held: list[tuple[float, Event]] = []  # EXECUTING events waiting for their explanation
        self._seq = 0

    def _event(self, kind: str, **data: Any) -> Event:
        self._seq += 1
        return {"type": kind, "seq": self._seq, **data}

    def ingest(self, topic: str, payload: dict[str, Any]) -> list[Event]:
        """Take one payload of ``topic``; return the events to push, in order."""
        if topic == "/plan":
            return [self._plan(payload)]
        if topic == "/explanation":
            return self._explanation(payload)
        if topic == "/plan_step":
            return self._step(payload)
        if topic == "/human/feedback":
            return self._feedback(payload)
        return []

    def _plan(self, p: dict[str, Any]) -> Event:
        self.plan_id = p["plan_id"]
        end: dict[str, Any] = {"index": len(p["steps"]), "action": None, "args": [], "text": "report that I am done"}
        self.steps = [dict(s, text=step_words(s)) for s in p["steps"]] + [end]
        self.status, self.verdicts = {}, {}
        self.explained = {k: v for k, v in self.explained.items() if k[0] == self.plan_id}
        self._held = [(t, e) for t, e in self._held if e["plan_id"] == self.plan_id]
        return self._event("plan", plan_id=self.plan_id, steps=self.steps, reason=p.get("reason", ""))

    def _explanation(self, p: dict[str, Any]) -> list[Event]:
        if is_event(p):  # what the executor did, in words: history only, no step changes
            ev = self._event("event", plan_id=p["plan_id"], index=p["step"]["index"] if "step" in p else None,
                             sentence=p["sentence"], event=p["event"])
            self.history.append(ev)
            return [ev]
        index = p["step"]["index"]
        if is_answer(p):
            ev = self._event("answer", plan_id=p["plan_id"], index=index, sentence=p["sentence"],
                             answer=p["answer"], question=p.get("question", "why"))
            if p["answer"] == "options":  # the menu of a "Why not…?": not history, only for the page that asked
                return [{**ev, "options": p.get("result", {}).get("options", [])}]
            self.history.append(ev)
            return [ev]
        self.explained[(p["plan_id"], index)] = p["sentence"]
        ev = self._event("explanation", plan_id=p["plan_id"], index=index, sentence=p["sentence"],
                         minimal=p["minimal"], strategy=p["strategy"])
        self.history.append(ev)
        out = [ev]
        ready = [e for _, e in self._held if (e["plan_id"], e["index"]) == (p["plan_id"], index)]
        self._held = [(t, e) for t, e in self._held if e not in ready]
        for e in ready:
            out.append(self._status(e))
        return out

    def _step(self, p: dict[str, Any]) -> list[Event]:
        index, status = p["step"]["index"], p["status"]
        ev = {"plan_id": p["plan_id"], "index": index, "status": status}
        if status == "EXECUTING" and p.get("explained") and (p["plan_id"], index) not in self.explained:
            self._held.append((self.clock(), ev))
            return []
        if any(e["plan_id"] == p["plan_id"] and e["index"] == index for _, e in self._held):
            self._held.append((self.clock(), ev))  # keep the step's own order: SUCCEEDED after EXECUTING
            return []
        return [self._status(ev)]

    def _status(self, ev: dict[str, Any]) -> Event:
        if ev["plan_id"] == self.plan_id:
            self.status[ev["index"]] = ev["status"]
        return self._event("step", **ev)

    def _feedback(self, p: dict[str, Any]) -> list[Event]:
        if p["kind"] == "summary":
            self.summary = {k: v for k, v in p.items() if k != "kind"}
            return [self._event("summary", summary=self.summary)]
        index = p["step"]["index"]
        if p["plan_id"] == self.plan_id:
            self.verdicts[index] = p["explicable"]
        ev = self._event("verdict", plan_id=p["plan_id"], index=index, explicable=p["explicable"])
        self.history.append(ev)
        return [ev]

    def release(self) -> list[Event]:
        """Give up waiting for explanations that are overdue: show their steps anyway."""
        now = self.clock()
        if not self._held or now - self._held[0][0] < self.hold_s:
            return []
        held, self._held = self._held, []
        return [self._status(e) for _, e in held]

    def snapshot(self) -> Event:
        """Everything a browser needs on connecting."""
        return {"type": "snapshot", "seq": self._seq, "plan_id": self.plan_id, "steps": self.steps,
                "status": {str(k): v for k, v in self.status.items()},
                "verdicts": {str(k): v for k, v in self.verdicts.items()},
                "history": list(self.history), "summary": self.summary}
