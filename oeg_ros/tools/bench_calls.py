"""``oeg bench --per-call``: what one planner call costs, through unified-planning and through the direct path.

Why: most of the oracle's calls are on states along one plan in one model,
and on small tasks the fixed cost of a call (process start, PDDL writing,
translation) is most of it. This times the same calls both ways: h* from
every forced state of the robot's plan, in M^R and in M^H.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from typing import Any

from oeg_ros.core.model import Model, Step, forced_states
from oeg_ros.core.oracle import Backend, PlanResult, Status


def time_calls(backend: Backend, queries: Sequence[tuple[Model, frozenset[tuple[str, ...]]]],
               timeout: float) -> tuple[list[float], list[int | None]]:
    """Return the wall time and the cost of each query, in order."""
    times: list[float] = []
    costs: list[int | None] = []
    for model, state in queries:
        start = time.monotonic()
        res = backend(model, state, timeout)
        times.append(time.monotonic() - start)
        costs.append(res.cost if res.status is Status.SOLVED else None)
    return times, costs


def per_call(name: str, robot: Model, human: Model, plan: Sequence[Step], timeout: float) -> list[str]:
    """Return report lines: calls, median and total seconds per path, and whether every cost agrees."""
    from oeg_ros.planners.engines import DirectBackend
    from oeg_ros.planners.pddl_io import UPBackend

    up = UPBackend("symk")
    queries = [(m, s) for m in (robot, human) for s in forced_states(m, plan)]
    up_t, up_c = time_calls(up, queries, timeout)
    direct = DirectBackend(up)
    d_t, d_c = time_calls(direct, queries, timeout)
    agree = "yes" if up_c == d_c else f"NO ({sum(a != b for a, b in zip(up_c, d_c))} differ)"
    wins = ", ".join(f"{k} {v}" for k, v in sorted(direct.wins.items()))
    return [
        f"{name:<8}{'up':<8}{len(up_t):>6}{statistics.median(up_t):>10.3f}{sum(up_t):>10.1f}",
        f"{name:<8}{'direct':<8}{len(d_t):>6}{statistics.median(d_t):>10.3f}{sum(d_t):>10.1f}"
        f"   same costs: {agree}; won: {wins}; fallbacks: {direct.fallbacks}",
    ]


class Trace:
    """Wrap the oracle's backend and keep one line per real planner call (``oeg bench --trace``).

    Why: a target that is out of reach is out of reach because of some
    call; this says which (the model as "M^R" or "M^H+n", the question, the
    seconds, the answer), so the figures can name it.
    """

    def __init__(self, inner: Any, robot: Model, human: Model) -> None:
        from oeg_ros.core.features import delta

        self.inner, self.robot, self.human = inner, robot, human
        self.bounded = getattr(inner, "bounded", False)
        self._delta = delta
        self.lines: list[str] = []
        if hasattr(inner, "below"):
            self.below = self._below

    def _label(self, model: Model) -> str:
        from oeg_ros.core.compound import COPY

        if COPY in model.action_map:
            return "marked"  # core/compound.py's task: no model between the two
        if model.actions == self.robot.actions and model.init == self.robot.init and model.goal == self.robot.goal:
            return "M^R"
        return f"M^H+{len(self._delta(model, self.human))}"

    def _note(self, model: Model, kind: str, start: float, res: PlanResult) -> PlanResult:
        cost = "-" if res.cost is None else str(res.cost)
        self.lines.append(f"    {self._label(model):<8}{kind:<14}{time.monotonic() - start:>8.2f} s  "
                          f"{res.status.value} {cost}")
        return res

    def __call__(self, model: Model, state: frozenset[tuple[str, ...]], timeout: float,
                 known: Any = None) -> PlanResult:
        start = time.monotonic()
        if known is not None:
            return self._note(model, f"h* (ub {known[0]})", start, self.inner(model, state, timeout, known))
        return self._note(model, "h*", start, self.inner(model, state, timeout))

    def _below(self, model: Model, state: frozenset[tuple[str, ...]], timeout: float, bound: int) -> PlanResult:
        start = time.monotonic()
        return self._note(model, f"< {bound}?", start, self.inner.below(model, state, timeout, bound))
