"""One search for the two questions a step asks: h*(s_k), and whether a_k starts an optimal plan from s_k.

Why: the judge's usual path asks h*(s_k) and then h*(s_k+1) (or whether
something from s_k+1 is cheap enough): two searches where the second one is
often the dear one. Both answers come from one search on the *marked* task
M' from s_k ∪ {first}:

* every action of M costs twice as much and deletes ``first``;
* a copy of the ground a_k, applicable only while ``first`` holds (so only
  as the first step), costs 2·c(a_k) − 1.

A plan of M' either starts with the copy (cost 2·(c(a_k) + cost of a plan
from s_k+1) − 1, odd) or never uses it (cost 2·cost of a plan from s_k,
even). So the optimal cost C' of M' is odd iff c(a_k) + h*(s_k+1) = h*(s_k),
i.e. iff a_k is explicable, and h*(s_k) = ⌈C'/2⌉ either way. The search must
be complete and optimal (a SOLVED answer of the oracle, or UNSOLVABLE when no
plan exists): nothing here is inferred from a search cut short.

What is learned goes back into the oracle as proofs about M itself: h*(s_k)
with its plan (and, when a_k is explicable, h*(s_k+1) with the rest of it),
or the lower bound h*(s_k+1) ≥ h*(s_k) − c(a_k) + 1 when it is not.
Kept apart from the oracle: it only uses the oracle's public calls.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace

from oeg_ros.core.model import ActionSchema, GroundAction, Model, State, Step, validate
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.proofs import PlanResult, Status

# A "cheaper?" answer faster than this came from the greedy scout (engines' portfolio), not a proof search.
QUICK_S = 0.5
FIRST = ("oeg-first",)  # the mark: true in the start state only
COPY = "oeg-first-step"  # the copy of a_k (no parameters: it is ground)


def marked(model: Model, ga: GroundAction) -> Model:
    """Return M' for a step whose ground action in ``model`` is ``ga`` (start it in s_k ∪ {FIRST})."""
    acts = tuple(replace(a, delete=a.delete | {FIRST}, cost=2 * a.cost) for a in model.actions)
    copy = ActionSchema(COPY, (), ga.pre | {FIRST}, ga.neg_pre, ga.add, ga.delete | {FIRST}, 2 * ga.cost - 1)
    return replace(model, actions=(*acts, copy), predicates=(*model.predicates, (FIRST[0], ())), has_costs=True,
                   init=model.init | {FIRST})


def explicable(oracle: Oracle, model: Model, here: State, step: Step, rest: Sequence[Step]) -> bool | None:
    """Decide whether ``step`` starts an optimal plan of ``model`` from ``here`` with one search.

    ``rest`` is the robot's plan after ``step`` (its cost, if valid, bounds
    the search). None: this query does not apply (a step of cost 0, or one
    not applicable in ``here``); the caller asks the usual way.
    """
    ga = model.ground(step)
    if ga.cost < 1 or not ga.applicable(here):
        return None
    nxt = ga.apply(here)
    m2 = marked(model, ga)
    start = here | {FIRST}
    hints = [(Step(COPY, ()), *rest)] if validate(model, rest, nxt).valid else []
    res = oracle.h(m2, start, hints=hints)
    if not res.solvable:
        oracle.record_optimal(model, here, PlanResult(Status.UNSOLVABLE))
        return False
    assert res.cost is not None and res.plan is not None
    h_here = (res.cost + 1) // 2
    if res.cost % 2:  # it starts with the copy: a_k is explicable, and the rest is optimal from s_k+1
        if not res.plan or res.plan[0].action != COPY:
            return None  # cannot happen for an optimal answer (every other plan costs an even sum)
        oracle.record_optimal(model, here, PlanResult(Status.SOLVED, h_here, (step, *res.plan[1:])))
        return True
    oracle.record_optimal(model, here, PlanResult(Status.SOLVED, h_here, res.plan))
    if oracle.use_cache:
        oracle.cache.at_least((oracle.cache.intern(model), nxt), h_here - ga.cost + 1)
    return False


def worth_it(oracle: Oracle, model: Model, here: State, nxt: State, hints: Sequence[Sequence[Step]] = (),
             lower: int = 0) -> bool:
    """Tell whether neither h*(s_k) nor h*(s_k+1) is known yet (otherwise the usual path needs one search at most)."""
    known = oracle.bounds(model, here, hints=hints, lower=lower)
    if known.answer() is not None:
        return False
    return oracle.bounds(model, nxt, hints=[h[1:] for h in hints]).answer() is None


def refuted(oracle: Oracle, model: Model, plan: Sequence[Step], states: Sequence[State], k: int,
            lower: int = 0) -> bool:
    """Tell whether one proof refutes a_k, where the usual path takes two (h*(s_k) exactly, then s_k+1).

    A plan from s_k cheaper than the robot's own rest (the greedy scout finds
    one in milliseconds when the human has a shortcut) bounds h*(s_k) from
    above by its cost V; one complete bounded search then proves that
    nothing from s_k+1 costs less than V − c(a_k) + 1, so
    c(a_k) + h*(s_k+1) > V ≥ h*(s_k). False means undecided (the usual path
    goes on with what was learned): nothing cheaper than the robot's rest
    (h*(s_k) is then exact and cached), or the bounded search found a plan.
    """
    here, nxt, cost = states[k], states[k + 1], model.ground(plan[k]).cost
    known = oracle.bounds(model, here, hints=[plan[k:]], lower=lower)
    low, up = known.low, known.high
    if low >= up or up == math.inf:
        return False
    began = time.monotonic()
    if not oracle.cheaper(model, here, int(up), hints=[plan[k:]], lower=lower):
        return False
    if time.monotonic() - began > QUICK_S:
        # The shortcut took a real search, not the greedy scout: it is probably the optimum, and the
        # usual path proves it with the plan just found as its bound; a second search would likely be
        # inconclusive (p06 in docs/bench). Speed only: either way the verdict rests on complete searches.
        return False
    known = oracle.bounds(model, here, hints=[plan[k:]], lower=lower)
    low, shortcut = known.low, known.high
    if shortcut == math.inf or low >= shortcut:
        return False  # known exactly now: the usual path decides from the cache
    return not oracle.cheaper(model, nxt, int(shortcut) - cost + 1, hints=[plan[k + 1:]])
