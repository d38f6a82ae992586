"""The seed paper's human-study measure, computed for a model of the human (docs/benchmarks.md).

The paper asks people to predict the robot's plan and reports the share of
the robot's actions that also appear in their prediction (OEG 0.783, MCE
0.753). Here the human model predicts: before step k runs (0-based), with
everything it has been told by then taken in (M_k), it predicts P_k, an
optimal plan of M_k from the forced state s_k, and

    share_k = |rest_k ∩ P_k| / |rest_k|,   rest_k = a_k .. a_{n-1},

counting ground actions as a multiset (order ignored; an action the robot
repeats must be predicted as often). The overall figure is the mean of
share_k over k = 0..n-1. P_k breaks ties in the robot's favour when the
robot's own rest is optimal in M_k (tie-robust: equally good plans are
equally good predictions); in explicability mode ``plan`` P_k is the plan
the planner returns, as in the paper. A model with no plan from s_k
predicts nothing (share 0).

One h* query per step, through the oracle: the Judge asks the same query to
decide explicability, so it is usually a cache hit.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

from oeg_ros.core.features import Change, apply_changes
from oeg_ros.core.model import Model, State, Step, forced_states, validate
from oeg_ros.core.oracle import Oracle

PAPER = {"oeg": 0.783, "mce": 0.753}
"""The paper's human-study figures (share of the robot's actions in the people's predicted plans)."""


def predicted_plan(oracle: Oracle, model: Model, state: State, rest: Sequence[Step], plan_mode: bool = False
                   ) -> tuple[Step, ...] | None:
    """Return P_k: the human model's predicted plan from ``state``, or None when it has none."""
    if plan_mode:
        ret = oracle.returned_plan(model, state)
        return ret.plan if ret.solvable else None
    best = oracle.h(model, state, hints=[tuple(rest)])
    if not best.solvable or best.cost is None:
        return None
    v = validate(model, rest, state)
    if v.valid and v.cost == best.cost:
        return tuple(rest)
    return best.plan


def share(rest: Sequence[Step], predicted: Sequence[Step] | None) -> float:
    """Return |rest ∩ predicted| / |rest| over ground actions as multisets (1.0 for an empty rest)."""
    if not rest:
        return 1.0
    if not predicted:
        return 0.0
    common = Counter(rest) & Counter(predicted)
    return sum(common.values()) / len(rest)


def overall(shares: Sequence[float | None]) -> float | None:
    """Return the mean of the steps' shares that could be computed (None if none)."""
    known = [s for s in shares if s is not None]
    return round(sum(known) / len(known), 3) if known else None


def shares_for(oracle: Oracle, human: Model, plan: Sequence[Step], parts: Sequence[tuple[int, Sequence[Change]]],
               plan_mode: bool = False) -> list[float]:
    """Return share_k for k = 0..n-1 for a human told ``parts`` ((step, changes)) just before their steps.

    The same human as the mock human: the changes of a sub-explanation are
    taken in at its step, before the step is judged and the rest predicted.
    """

    by_step: dict[int, list[Change]] = {}
    for step, changes in parts:
        by_step.setdefault(step, []).extend(changes)
    out, model, told = [], human, False
    states = forced_states(model, plan)
    for k in range(len(plan)):
        if by_step.get(k):
            model, told = apply_changes(model, by_step[k]), True
        if told:
            states, told = forced_states(model, plan), False
        rest = plan[k:]
        out.append(round(share(rest, predicted_plan(oracle, model, states[k], rest, plan_mode)), 3))
    return out
