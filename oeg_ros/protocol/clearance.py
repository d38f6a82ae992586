"""What the explainer publishes for a step: its sub-explanation and its clearance (ROS-free values).

:class:`~oeg_ros.protocol.session.Session` returns them; the node turns them
into /explanation and /explainer/status payloads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from oeg_ros.core.features import Change
from oeg_ros.core.model import Step
from oeg_ros.protocol.messages import changes_json, step_json


@dataclass(frozen=True)
class Explanation:
    """One sub-explanation as given on /explanation."""

    plan_id: str
    index: int
    step: Step | None
    changes: tuple[Change, ...]
    sentence: str
    strategy: str
    minimal: bool
    # Why it is not minimal: "deadline" (a safe explanation, docs/deadlines.md), "planner" (a planner
    # failure's fallback) or "no_subset" (mode plan: no subset qualified); "" when minimal.
    reason: str = ""

    def payload(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "plan_id": self.plan_id,
            "step": step_json(self.index, self.step),
            "changes": changes_json(self.changes),
            "sentence": self.sentence,
            "strategy": self.strategy,
            "minimal": self.minimal,
        }
        if not self.minimal:
            out["reason"] = self.reason or "no_subset"
        return out


@dataclass(frozen=True)
class Clearance:
    """The answer to a PENDING step: the explanation to publish first (if any), then the status."""

    plan_id: str
    index: int
    explanation: Explanation | None
    message: str = ""
    earlier: tuple[Change, ...] = ()  # explained for this step before a restart: not said again

    def status_payload(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "plan_id": self.plan_id,
            "index": self.index,
            "status": "CLEARED",
            "changes": changes_json(self.explanation.changes if self.explanation else self.earlier),
        }
        if self.explanation is not None:
            out["minimal"] = self.explanation.minimal
            if not self.explanation.minimal:
                out["reason"] = self.explanation.reason or "no_subset"
        if self.message:
            out["message"] = self.message[:1000]
        return out


@dataclass(frozen=True)
class Worked:
    """What one :meth:`Session.work` call did: the steps it cleared (to publish) and what it decided."""

    clearances: tuple[Clearance, ...] = ()
    what: str = ""
