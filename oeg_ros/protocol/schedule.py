"""What is due where in the current plan, and how far the explicability scan has got.

The anytime explainer clears a step as soon as the scan has decided it: the
step needs nothing, or its sub-explanation is known. A :class:`Schedule` is
that knowledge as one immutable value, so the explainer's scan thread can
build the next one while the node answers PENDING steps from the current one
(under the session's lock), and a test can compare two schedules with ``==``.

Indices are local to the current plan (0-based; ``end`` is the end of the
plan, "after the last action"). Plan identity and staleness live elsewhere:
a schedule belongs to whichever plan the session holds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from oeg_ros.core.features import Change
from oeg_ros.core.strategies import Progress, SubExplanation


@dataclass(frozen=True)
class Schedule:
    """Steps ``< scanned`` are decided; ``due`` holds the sub-explanations among them, in step order."""

    end: int = 0
    scanned: int = 0
    due: tuple[SubExplanation, ...] = ()
    failure: str = ""  # why the last scan stopped early (a planner timeout or error); "" when none did

    @classmethod
    def complete(cls, end: int, due: tuple[SubExplanation, ...] = ()) -> Schedule:
        """Return a schedule that has decided every step (no scan needed)."""
        return cls(end, end + 1, due)

    @property
    def done(self) -> bool:
        return self.scanned > self.end

    def decided(self, index: int) -> bool:
        return index < self.scanned

    def at(self, index: int) -> SubExplanation | None:
        """Return what is due just before step ``index`` (None: nothing, or not decided yet)."""
        return next((p for p in self.due if p.step == index), None)

    def told_between(self, since: int, index: int) -> frozenset[Change]:
        """Return every change due at steps ``since..index-1`` (what a scan from ``since`` has added)."""
        return frozenset(c for p in self.due if since <= p.step < index for c in p.changes)

    def advanced(self, item: Progress) -> Schedule:
        """Return the schedule with one more item of the scan taken in (it must be the next step)."""
        if item.step != self.scanned:
            raise ValueError(f"scan item for step {item.step}, but step {self.scanned} is next")
        due = self.due + (item,) if isinstance(item, SubExplanation) and item.changes else self.due
        return replace(self, scanned=item.step + 1, due=due, failure="")

    def restarted(self, start: int) -> Schedule:
        """Return the schedule as a new scan from ``start`` sees it: entries from ``start`` on are forgotten."""
        return replace(self, scanned=start, due=tuple(p for p in self.due if p.step < start), failure="")

    def failed(self, reason: str) -> Schedule:
        return replace(self, failure=reason)
