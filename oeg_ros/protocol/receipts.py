"""The executor's receipts: what the explainer said in this run, bounded, for the PENDING ``record``.

A restarted explainer learns from the ``record`` of the next PENDING what was
explained already (so it neither repeats nor skips an explanation). What it
needs is small: every change told so far, and for the current plan which
step each was told before. So the receipts keep

* for the current plan, one entry per step, accepted only for a step the
  executor has reached (announced PENDING), and only once;
* for the current plan, the changes answers told (a why-not may tell the
  person differences; docs/questions.md), each change once, filed under the
  step the answer was about and marked ``"kind": "answer"`` in the record,
  because they were no explanation of that step;
* for the earlier plans of the run, only the set of changes told, merged
  (one change once, however many plans repeated it);

and the whole record stays under :data:`RECORD_BYTES` however long the
mission or however many explanations another node forges: the oldest
knowledge goes first, and each eviction is counted (/diagnostics).
"""

from __future__ import annotations

import json
from collections import Counter, OrderedDict
from typing import Any

from oeg_ros.protocol.messages import MAX_BYTES, DuplicateMessage, MessageError, OutOfTurnMessage, StaleMessage
from oeg_ros.protocol.tracking import is_older

RECORD_BYTES = MAX_BYTES // 2
"""Largest record sent (JSON bytes): a PENDING with it stays well under :data:`MAX_BYTES`."""
CHANGES_PER_ENTRY = 1000  # the schema's maxItems for a list of changes


def _size(value: Any) -> int:
    return len(json.dumps(value, separators=(",", ":")).encode("utf-8"))


def _key(change: dict[str, Any]) -> str:
    return json.dumps(change, sort_keys=True)


class Receipts:
    """Bounded receipts of one executor run."""

    def __init__(self, limit_bytes: int = RECORD_BYTES) -> None:
        self.plan_id: str | None = None
        self.steps = 0
        self.reached = -1  # the highest step announced PENDING in the current plan
        self.current: OrderedDict[int, list[dict[str, Any]]] = OrderedDict()
        self.answered: OrderedDict[str, tuple[int, dict[str, Any]]] = OrderedDict()  # change key -> (step, change)
        self.history: OrderedDict[str, dict[str, Any]] = OrderedDict()  # change key -> change, earlier plans
        self.history_plan = ""  # the plan the history entries are filed under (the last one retired)
        self.limit = limit_bytes
        self.evicted = 0
        self._history_bytes = 0  # JSON bytes of the history's changes, and of the current entries
        self._current_bytes: dict[int, int] = {}
        self._answered_bytes = 0  # JSON bytes of the answers' changes; how many each step has; their entries
        self._answered_at: Counter[int] = Counter()
        self._answer_entries = 0

    def new_plan(self, plan_id: str, steps: int) -> None:
        """Start the receipts of a new plan; the previous plan's changes join the history."""
        if self.plan_id is not None:
            told = [c for changes in self.current.values() for c in changes]
            told += [c for _, c in self.answered.values()]
            self._remember(self.plan_id, told)
        self.plan_id, self.steps, self.reached = plan_id, steps, -1
        self.current, self._current_bytes = OrderedDict(), {}
        self.answered, self._answered_bytes, self._answered_at, self._answer_entries = OrderedDict(), 0, Counter(), 0
        self._trim()

    def reach(self, index: int) -> None:
        """Note that step ``index`` of the current plan is announced (explanations for it may come)."""
        self.reached = max(self.reached, index)

    def add(self, plan_id: str, index: int, changes: list[dict[str, Any]]) -> bool:
        """Record that ``changes`` were explained before step ``index``; return False if nothing to record.

        Raise for a plan that is not current, a step not reached yet (no
        explainer explains ahead of the executor) or a step recorded already
        with other changes.
        """
        if not changes:
            return False
        if plan_id != self.plan_id:
            raise StaleMessage(f"explanation for plan {plan_id}, not the current plan {self.plan_id}")
        if index > self.steps:
            raise MessageError(f"explanation for step {index}, beyond the end of plan {plan_id}")
        if index > self.reached:
            raise OutOfTurnMessage(f"explanation for step {index} of plan {plan_id}, which the executor has not "
                                   f"reached (at step {self.reached})")
        if index in self.current:
            if self.current[index] == changes:
                return False  # heard on /explanation, then again with the clearance
            raise DuplicateMessage(f"step {index} of plan {plan_id} was explained already, with other changes")
        self.current[index] = list(changes)
        self._current_bytes[index] = _size({"plan_id": plan_id, "index": index, "changes": changes}) + 1
        self._trim()
        return True

    def _remember(self, plan_id: str, told: list[dict[str, Any]]) -> None:
        """Merge ``told`` (of the earlier plan ``plan_id``) into the history, the newest last."""
        for c in told:
            key = _key(c)
            if key in self.history:
                del self.history[key]
            else:
                self._history_bytes += _size(c) + 1
            self.history[key] = c  # the newest last: evictions take the oldest knowledge
        if told and (not self.history_plan or is_older(self.history_plan, plan_id)):
            self.history_plan = plan_id  # entries are filed under the newest earlier plan

    def tell(self, plan_id: str, index: int, changes: list[dict[str, Any]]) -> bool:
        """Record that an answer about step ``index`` told ``changes``; return False if none is new.

        An answer about an earlier plan of the run (asked before a replan,
        answered after it) joins the earlier plans' changes. Raise for any
        other plan that is not current, or a step beyond its end. Any
        step of the plan will do (a question may look ahead), and a change an
        earlier answer told is kept once: two answers may well tell the
        same difference, as the explainer's :meth:`Session.tell` allows.
        """
        if not changes:
            return False
        if is_older(plan_id, self.plan_id):
            # A why-not answered while the executor replanned: what it told is still known to the person.
            fresh_old = [c for c in changes if _key(c) not in self.history]
            self._remember(plan_id, fresh_old)
            self._trim()
            return bool(fresh_old)
        if plan_id != self.plan_id:
            raise StaleMessage(f"answer for plan {plan_id}, not the current plan {self.plan_id}")
        if index > self.steps:
            raise MessageError(f"answer about step {index}, beyond the end of plan {plan_id}")
        fresh = {key: c for c in changes if (key := _key(c)) not in self.answered}
        for key, c in fresh.items():
            self.answered[key] = (index, c)
            self._answered_bytes += _size(c) + 1
            self._count_answered(index, 1)
        self._trim()
        return bool(fresh)

    def record(self) -> list[dict[str, Any]]:
        """Return the record for a PENDING: the history (in chunks), this plan's entries by step, its answers."""
        out: list[dict[str, Any]] = []
        told = list(self.history.values())
        for i in range(0, len(told), CHANGES_PER_ENTRY):
            out.append({"plan_id": self.history_plan, "index": 0, "changes": told[i:i + CHANGES_PER_ENTRY]})
        out += [{"plan_id": self.plan_id, "index": i, "changes": c} for i, c in sorted(self.current.items())]
        by_step: dict[int, list[dict[str, Any]]] = {}
        for index, c in self.answered.values():
            by_step.setdefault(index, []).append(c)
        for index, cs in sorted(by_step.items()):
            for i in range(0, len(cs), CHANGES_PER_ENTRY):
                out.append({"kind": "answer", "plan_id": self.plan_id, "index": index,
                            "changes": cs[i:i + CHANGES_PER_ENTRY]})
        return out

    def size(self) -> int:
        """Return (an upper bound of) the JSON bytes of :meth:`record`."""
        chunks = -(-len(self.history) // CHANGES_PER_ENTRY)
        return (2 + self._history_bytes + chunks * (60 + len(self.history_plan)) + sum(self._current_bytes.values())
                + self._answered_bytes + self._answer_entries * (80 + len(self.plan_id or "")))

    def _count_answered(self, index: int, by: int) -> None:
        """Count an answer's change in or out at step ``index``, and the record entries they take."""
        before = self._answered_at[index]
        self._answered_at[index] = before + by
        self._answer_entries += -(-(before + by) // CHANGES_PER_ENTRY) - -(-before // CHANGES_PER_ENTRY)
        if not self._answered_at[index]:
            del self._answered_at[index]

    def _trim(self) -> None:
        """Drop the oldest knowledge until the record fits its byte budget (counted).

        Earlier plans' changes go first, then this plan's answers (oldest
        first), and this plan's explanations last: they also say which step
        each was given before, so that a restarted explainer neither repeats
        nor skips one.
        """
        while (self.history or self.answered or self.current) and self.size() > self.limit:
            if self.history:
                _, c = self.history.popitem(last=False)
                self._history_bytes -= _size(c) + 1
            elif self.answered:
                _, (index, c) = self.answered.popitem(last=False)
                self._answered_bytes -= _size(c) + 1
                self._count_answered(index, -1)
            else:
                index, _ = self.current.popitem(last=False)
                del self._current_bytes[index]
            self.evicted += 1
