"""The scans that feed a :class:`~oeg_ros.protocol.session.Session`'s schedule, one item per step.

Kept apart from the session because they hold no state of it: each is a
generator over the core's :meth:`~oeg_ros.core.strategies.Reconciler.scan`
(online strategies) or one whole-plan run (mce, mme), in the local step
numbers of the current plan, and the session only decides which to start
and when to drop one.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

from oeg_ros.core.errors import PlanError
from oeg_ros.core.features import Change, mentions
from oeg_ros.core.model import Model, Step, forced_states, validate
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.proofs import PlanResult, Status
from oeg_ros.core.strategies import Passed, Progress, Reconciler, SubExplanation, sort_changes


@dataclass
class Scan:
    """The iterator feeding the schedule, with where it started and what it took as known."""

    items: Iterator[Progress]
    start: int
    given: frozenset[Change]


def online(rec: Reconciler, offset: int, start: int, known: frozenset[Change], minimal: bool,
           cancelled: Callable[[], bool]) -> Iterator[Progress]:
    """Yield oeg's (or oeg-minimal's) items from local step ``start`` on; the core sees prefix + steps."""
    for item in rec.scan(minimal=minimal, given=known, start=offset + start, cancelled=cancelled):
        if isinstance(item, Passed):
            yield Passed(item.step - offset)
        else:
            yield SubExplanation(item.step - offset, item.changes, item.minimal)


def up_front(rec: Reconciler, told: Model, strategy: str, n: int, cancelled: Callable[[], bool]) -> Iterator[Progress]:
    """Yield mce's or mme's one explanation before step 0 (for the human model ``told``), then every step passed."""
    whole = Reconciler(rec.robot, told, rec.plan, rec.oracle, rec.mode, cancelled=cancelled,
                       optimal=rec.judge.regrets is None)
    parts = whole.run(strategy, 0).parts
    if parts:
        yield SubExplanation(0, parts[0].changes, parts[0].minimal)
    yield from (Passed(k) for k in range(1 if parts else 0, n + 1))


def fallback_changes(pool: Iterable[Change], told: frozenset[Change], action: str | None) -> tuple[Change, ...]:
    """Return what a step gets when the planner failed on it: the untold differences touching its action, or all."""
    rest = [c for c in pool if c not in told]
    touching = [c for c in rest if mentions(c, action)]
    return sort_changes(touching or rest, action)


def unfit(robot: Model, plan_id: str, full: tuple[Step, ...]) -> str | None:
    """Return why ``full`` (prefix + steps) cannot be explained against ``robot`` at all, or None."""
    try:
        v = validate(robot, full)
    except PlanError as err:
        return f"plan {plan_id} does not fit the robot model: {err}"
    return None if v.valid else f"plan {plan_id} is not a valid plan of the explainer's robot model"


def learn_optimum(oracle: Oracle, robot: Model, prefix: tuple[Step, ...], steps: tuple[Step, ...]) -> None:
    """Give the oracle what an optimal executor proved: ``steps`` are optimal in M^R after ``prefix``."""
    here = forced_states(robot, prefix + steps)[len(prefix)]
    oracle.record_optimal(robot, here, PlanResult(Status.SOLVED, validate(robot, steps, here).cost, steps))
