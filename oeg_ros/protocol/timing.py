"""Where the robot waited: the executor's step clock, its three figures, and the nodes' event logs.

Online explanation is only worth its name if the robot rarely stands still
for the explainer. The executor measures it with a :class:`StepClock`
(first clearance, total wait, whole run; published on /diagnostics and
printed by ``oeg demo``). For a picture of a run, nodes given a
``timeline_file`` parameter append their events to it as JSON lines
(:class:`EventLog`): the executor when each step was announced, cleared,
started and finished, the explainer when its scan worked and how many
planner calls that took. Wall-clock times (``time.time()``) make the files
of different processes comparable. ROS-free, so the demo can read them.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

STEP_EVENTS = ("announced", "cleared", "started", "finished", "failed")


@dataclass(frozen=True)
class Timing:
    """The three figures of one mission, in seconds (None: not reached yet), and its longest single wait."""

    first_clearance_s: float | None
    waited_s: float
    run_s: float | None
    longest_wait_s: float = 0.0  # what a wait bound (docs/deadlines.md) is judged by

    def line(self) -> str:
        """Return the ``timing:`` line ``oeg demo`` ends with."""
        def fmt(x: float | None) -> str:
            return "?" if x is None else f"{x:.2f}"

        return f"timing: first_clearance_s={fmt(self.first_clearance_s)} waited_s={fmt(self.waited_s)} " \
               f"run_s={fmt(self.run_s)}"

    def values(self) -> dict[str, str]:
        """Return the figures as /diagnostics values."""
        out = {"waited_s": f"{self.waited_s:.2f}", "longest_wait_s": f"{self.longest_wait_s:.2f}"}
        if self.first_clearance_s is not None:
            out["first_clearance_s"] = f"{self.first_clearance_s:.2f}"
        if self.run_s is not None:
            out["run_s"] = f"{self.run_s:.2f}"
        return out


class StepClock:
    """Accumulate the executor's figures from its events, in constant memory (missions may be long).

    first clearance: from the first plan's publication until step 0 may run
    (its clearance, or its start when no clearance came); waited: the sum,
    over every step of every plan, of the time from its first announcement
    to its start (longest: the largest of those); run: from the first publication to the last step's end.
    """

    def __init__(self) -> None:
        self.published: float | None = None
        self.first_clear: float | None = None
        self.waited = 0.0
        self.longest = 0.0
        self.last: float | None = None
        self._announced: tuple[str, int, float] | None = None

    def event(self, kind: str, plan_id: str, index: int | None = None, t: float = 0.0) -> None:
        if kind == "plan":
            if self.published is None:
                self.published = t
        elif kind == "announced":
            if self._announced is None or self._announced[:2] != (plan_id, index):
                self._announced = (plan_id, int(index or 0), t)
        elif kind in ("cleared", "started") and self.first_clear is None:
            self.first_clear = t
        if kind == "started" and self._announced is not None and self._announced[:2] == (plan_id, index):
            wait = max(0.0, t - self._announced[2])
            self.waited += wait
            self.longest = max(self.longest, wait)
            self._announced = None
        if kind in ("finished", "failed"):
            self.last = t

    def figures(self) -> Timing:
        if self.published is None:
            return Timing(None, self.waited, None, self.longest)
        first = None if self.first_clear is None else self.first_clear - self.published
        run = None if self.last is None else self.last - self.published
        return Timing(first, self.waited, run, self.longest)

    @classmethod
    def from_events(cls, events: Iterable[dict[str, Any]]) -> StepClock:
        """Rebuild the clock from an executor's event log (what the demo does after a run)."""
        clock = cls()
        for e in sorted(events, key=lambda e: e["t"]):
            if e.get("node") == "executor":
                clock.event(e["event"], e.get("plan_id", ""), e.get("index"), e["t"])
        return clock


class EventLog:
    """Append events as JSON lines to a file, flushed at once; a no-op without a path. Thread-safe."""

    def __init__(self, path: str | Path | None, node: str) -> None:
        self.node = node
        self._lock = threading.Lock()
        self._fh: TextIO | None = Path(path).open("a", encoding="utf-8") if path else None

    def write(self, event: str, t: float, **fields: Any) -> None:
        if self._fh is None:
            return
        line = json.dumps({"node": self.node, "event": event, "t": round(t, 4), **fields}, sort_keys=True)
        with self._lock:
            if self._fh is not None:
                self._fh.write(line + "\n")
                self._fh.flush()

    def close(self) -> None:
        with self._lock:
            if self._fh is not None:
                self._fh.close()
                self._fh = None


def read_events(paths: Iterable[str | Path]) -> list[dict[str, Any]]:
    """Return the events of several logs in time order (missing files and torn last lines are skipped)."""
    return sorted(_read(paths), key=lambda e: e["t"])


def _read(paths: Iterable[str | Path]) -> Iterator[dict[str, Any]]:
    for p in paths:
        path = Path(p)
        if not path.is_file():
            continue
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                e = json.loads(line)
            except ValueError:
                continue  # a node killed mid-write
            if isinstance(e, dict) and isinstance(e.get("t"), int | float):
                yield e
