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

from oeg_ros.core.model import Model, Step, forced_states
from oeg_ros.core.oracle import Backend, Status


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
