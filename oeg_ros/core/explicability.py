"""Explicability of one step of the robot's plan in a human model (docs/semantics.md).

A step is explicable when it starts *some* optimal continuation of what the
human has seen (tie-robust, the default), or, in the paper-faithful ``plan``
mode, when the planner's own plan from there starts with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import Enum

from oeg_ros.core.errors import ModelError, PlanError
from oeg_ros.core.model import GroundAction, Model, State, Step, forced_states, validate
from oeg_ros.core.oracle import Oracle


class Mode(str, Enum):
    TIE_ROBUST = "tie-robust"
    PLAN = "plan"


MODES = tuple(m.value for m in Mode)  # the mode names every option and parameter accepts


class Judge:
    """Decide explicability of the steps of one robot plan, memoising per model.

    Step indices are 0-based; index ``len(plan)`` is the end of the plan
    ("after the last action"), explicable iff the goal of the model holds.
    """

    def __init__(
        self, oracle: Oracle, plan: Sequence[Step], mode: Mode = Mode.TIE_ROBUST, naive: bool = False
    ) -> None:
        self.oracle = oracle
        # naive: the definition read literally (two fresh h* per step, no
        # memo, no shortcuts) -- the baseline that `oeg bench --naive` measures.
        self.naive = naive
        self.plan = tuple(plan)
        self.mode = Mode(mode)
        self._states: dict[object, list[State]] = {}
        self._memo: dict[tuple[object, int], bool] = {}

    @property
    def n(self) -> int:
        return len(self.plan)

    def states(self, model: Model) -> list[State]:
        key = (model.actions, model.init)
        if key not in self._states:
            self._states[key] = forced_states(model, self.plan)
        return self._states[key]

    def explicable(self, model: Model, k: int) -> bool:
        if self.naive:
            return self._explicable(model, k)
        key = ((model.actions, model.init, model.goal), k)
        if key not in self._memo:
            self._memo[key] = self._explicable(model, k)
        return self._memo[key]

    def first_inexplicable(self, model: Model, start: int = 0, stop: int | None = None) -> int | None:
        """Return the first step in ``start..stop`` (inclusive, default the end) not explicable."""
        last = self.n if stop is None else stop
        for k in range(start, last + 1):
            if not self.explicable(model, k):
                return k
        return None

    def _explicable(self, model: Model, k: int) -> bool:
        states = self.states(model)
        if k == self.n:
            return model.goal <= states[k]
        step = self.plan[k]
        ga = model.ground(step)
        if not ga.applicable(states[k]):
            return False
        if self.mode is Mode.PLAN:
            ret = self.oracle.returned_plan(model, states[k])
            return bool(ret.solvable and ret.plan and ret.plan[0] == step)
        lower = self._lower(model, states, k)
        if not self.naive and self._refuted(model, states, k, lower):
            return False
        here = self.oracle.h(model, states[k], hints=[self.plan[k:]], lower=lower)
        if not here.solvable:
            return False
        assert here.plan is not None and here.cost is not None
        if here.plan and here.plan[0] == step and not self.naive:
            # An optimal plan from s_k starts with a_k: its tail bounds h*(s_k+1).
            return True
        if not self.naive and ga.cost + self.oracle.bounds(model, states[k + 1])[0] > here.cost:
            return False  # h*(s_k) is known now, and h*(s_k+1) is already too high
        # h*(s_k) <= c(a_k) + h*(s_k+1): a plan from s_k+1 that meets this
        # bound proves a_k explicable with no planner call. Candidates: the
        # robot's own rest, and the optimal plan just found with a step of
        # the same ground effects as a_k taken out (the planner often returns
        # the same actions in another equally good order).
        hints = [self.plan[k + 1 :]]
        same = [i for i, s in enumerate(here.plan) if self._same_effect(model, s, ga)]
        hints += [here.plan[:i] + here.plan[i + 1 :] for i in same]
        after = self.oracle.h(model, states[k + 1], hints=hints, lower=here.cost - ga.cost)
        return after.solvable and after.cost is not None and ga.cost + after.cost == here.cost

    def _refuted(self, model: Model, states: list[State], k: int, lower: int) -> bool:
        """Tell whether known bounds already prove c(a_k) + h*(s_k+1) > h*(s_k).

        A candidate change that does not touch why the human finds a_k
        wasteful leaves the human's cheaper plan valid (an upper bound on
        h*(s_k)) and the relaxed model's h*(s_k+1) a lower bound: such
        candidates are rejected without a planner call.
        """
        low_next, _ = self.oracle.bounds(model, states[k + 1])
        if low_next == math.inf:
            return True
        _, up_here = self.oracle.bounds(model, states[k], hints=[self.plan[k:]], lower=lower)
        return model.ground(self.plan[k]).cost + low_next > up_here

    @staticmethod
    def _same_effect(model: Model, step: Step, ga: GroundAction) -> bool:
        """Tell whether ``step`` does what ``ga`` does (same ground effects and cost), whatever its other arguments."""
        other = model.ground(step)
        return other.add == ga.add and other.delete == ga.delete and other.cost == ga.cost

    def _lower(self, model: Model, states: list[State], k: int) -> int:
        """Return h*(s_k-1) - c(a_k-1) when a_k-1 is applicable and h*(s_k-1) is known, else 0."""
        if k == 0:
            return 0
        prev = self.oracle.peek(model, states[k - 1])
        ga = model.ground(self.plan[k - 1])
        if prev is None or prev.cost is None or not ga.applicable(states[k - 1]):
            return 0
        return max(0, prev.cost - ga.cost)

    def plan_optimal(self, model: Model) -> bool:
        """Tell whether the robot plan is valid and optimal in ``model`` (mode-aware)."""
        v = validate(model, self.plan)
        if not v.valid:
            return False
        if self.mode is Mode.PLAN:
            ret = self.oracle.returned_plan(model, model.init)
            return ret.solvable and ret.plan == self.plan
        best = self.oracle.h(model, model.init, hints=[self.plan])
        return best.solvable and best.cost == v.cost


def check_robot_plan(oracle: Oracle, robot: Model, plan: Sequence[Step]) -> int:
    """Return the plan's cost; raise PlanError unless it is valid and optimal in M^R."""
    v = validate(robot, plan)
    if v.failed_step is not None:
        missing = " ".join("(" + " ".join(a) + ")" for a in sorted(v.missing))
        raise PlanError(
            f"robot plan is invalid in M^R: step {v.failed_step} {plan[v.failed_step].text()} "
            f"needs {missing}"
        )
    if not v.goal_reached:
        raise PlanError("robot plan is invalid in M^R: it does not reach the goal")
    best = oracle.h(robot, robot.init, hints=[plan])
    if not best.solvable or best.cost is None:
        raise ModelError("the robot model M^R has no plan to its goal (unsolvable)")
    if best.cost < v.cost:
        raise PlanError(f"robot plan is not optimal in M^R: it costs {v.cost}, the optimal cost is {best.cost}")
    return v.cost
