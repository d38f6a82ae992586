"""The executor's receipts: what the explainer said in this run, bounded, for the PENDING ``record``.

A restarted explainer learns from the ``record`` of the next PENDING what was
explained already (so it neither repeats nor skips an explanation). What it
needs is small: every change told so far, and for the current plan which
step each was told before. So the receipts keep

* for the current plan, one entry per step, accepted only for a step the
  executor has reached (announced PENDING), and only once;
* for the earlier plans of the run, only the set of changes told, merged
  (one change once, however many plans repeated it);

and the whole record stays under :data:`RECORD_BYTES` however long the
mission or however many explanations another node forges: the oldest
knowledge goes first, and each eviction is counted (/diagnostics).
"""

from __future__ import annotations

import json
from collections import OrderedDict
from typing import Any

from oeg_ros.protocol.messages import MAX_BYTES, DuplicateMessage, MessageError, OutOfTurnMessage, StaleMessage

RECORD_BYTES = MAX_BYTES // 2
"""Largest record sent (JSON bytes): a PENDING with it stays well under :data:`MAX_BYTES`."""
CHANGES_PER_ENTRY = 1000  # the schema's maxItems for a list of changes


def _size(value: Any) -> int:
    return len(json.dumps(value, separators=(",", ":")).encode("utf-8"))


class Receipts:
    """Bounded receipts of one executor run."""

    def __init__(self, limit_bytes: int = RECORD_BYTES) -> None:
        self.plan_id: str | None = None
        self.steps = 0
        self.reached = -1  # the highest step announced PENDING in the current plan
        self.current: OrderedDict[int, list[dict[str, Any]]] = OrderedDict()
        self.history: OrderedDict[str, dict[str, Any]] = OrderedDict()  # change key -> change, earlier plans
        self.history_plan = ""  # the plan the history entries are filed under (the last one retired)
        self.limit = limit_bytes
        self.evicted = 0
        self._history_bytes = 0  # JSON bytes of the history's changes, and of the current entries
        self._current_bytes: dict[int, int] = {}

    def new_plan(self, plan_id: str, steps: int) -> None:
        """Start the receipts of a new plan; the previous plan's changes join the history."""
        if self.plan_id is not None:
            for changes in self.current.values():
                for c in changes:
                    key = json.dumps(c, sort_keys=True)
                    if key in self.history:
                        del self.history[key]
                    else:
                        self._history_bytes += _size(c) + 1
                    self.history[key] = c  # the newest last: evictions take the oldest knowledge
            if self.current:
                self.history_plan = self.plan_id
        self.plan_id, self.steps, self.reached = plan_id, steps, -1
        self.current, self._current_bytes = OrderedDict(), {}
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

    def record(self) -> list[dict[str, Any]]:
        """Return the record for a PENDING: the history (in chunks), then this plan's entries by step."""
        out: list[dict[str, Any]] = []
        told = list(self.history.values())
        for i in range(0, len(told), CHANGES_PER_ENTRY):
            out.append({"plan_id": self.history_plan, "index": 0, "changes": told[i:i + CHANGES_PER_ENTRY]})
        out += [{"plan_id": self.plan_id, "index": i, "changes": c} for i, c in sorted(self.current.items())]
        return out

    def size(self) -> int:
        """Return (an upper bound of) the JSON bytes of :meth:`record`."""
        chunks = -(-len(self.history) // CHANGES_PER_ENTRY)
        return 2 + self._history_bytes + chunks * (60 + len(self.history_plan)) + sum(self._current_bytes.values())

    def _trim(self) -> None:
        """Drop the oldest knowledge until the record fits its byte budget (counted)."""
        while (self.history or self.current) and self.size() > self.limit:
            if self.history:
                _, c = self.history.popitem(last=False)
                self._history_bytes -= _size(c) + 1
            else:
                index, _ = self.current.popitem(last=False)
                del self._current_bytes[index]
            self.evicted += 1
